"""What TorchRL's loss module adds to a Q-learning update on the state vector.

    python benchmarks/loss_overhead.py --algos dqn vdn      # results/speed/loss_overhead/

For each algorithm at the training defaults (state, cube, batch 128, one torch thread) the real
learner is built as a run builds it (`build_agent`), its replay buffer filled from a rollout of
the real envs under its collection policy, and minibatches sampled from it. Each round times, on
the same minibatch:

- learner: the algorithm's `update`: TorchRL's loss (`DQNLoss`, or vdn's mixing loss), its
  backward, the gradient clip, the fused Adam step and the target network's step;
- plain torch: the same arithmetic against copies of the same network: the double-Q target
  from the online and target networks' next-state values (summed over the joints for vdn),
  the Huber loss, backward, clip, fused Adam, the hard target copy at its period (checked
  first to give the learner's loss on the same weights);
- sample: one `buffer.sample()` of the learner's buffer (a part of every update in training).

The learner's time over the plain update's is what the loss module's own work (its
functional-parameter calls, tensordict bookkeeping) costs on top of the arithmetic. Rounds
alternate the rows so that load drift on a shared machine falls on all alike; the table gives
medians.
"""
from __future__ import annotations

import argparse
import copy
import os
import statistics
import sys
import tempfile
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)

ROWS = ("learner", "plain torch", "sample")
ALGOS = ("dqn", "vdn")  # the Q-learners whose update `plain_update` writes out
ROLLOUT_STEPS = 100  # per env: 400 transitions of the real task to sample minibatches from


class PlainUpdate:
    """The update `agent.update` makes, written in plain torch on copies of its Q network and
    target (`network`, `target`), with an optimizer like `optimizer`, on one `minibatch`.
    Built only where its loss on the minibatch is the learner's (AssertionError otherwise)."""

    def __init__(self, agent, optimizer, minibatch):
        import torch

        config, keys = agent.config, agent.keys
        self.network = copy.deepcopy(agent.policy[0].module)
        self.target = copy.deepcopy(self.network).requires_grad_(False)
        self.parameters = list(self.network.parameters())
        self.optimizer = torch.optim.Adam(self.parameters, lr=optimizer.defaults["lr"],
                                          fused=True)
        self.inputs = [minibatch[key] for key in keys.inputs]
        self.next_inputs = [minibatch["next", key] for key in keys.inputs]
        self.action = minibatch[keys.action].unsqueeze(-1)
        self.reward = minibatch["next", "reward"].squeeze(-1)
        self.alive = (~minibatch["next", "terminated"]).squeeze(-1).float()
        self.gamma = config.gamma
        self.joint = agent.face == "joint"  # vdn: per-joint values, summed as its mixer does
        self.period, self.updates = config.algorithm.target_update_period, 0
        if not self.period:
            raise ValueError("the plain update copies its target at target_update_period; "
                             "the training default must set one")
        with torch.no_grad():
            learners, own = float(agent.loss(minibatch.clone())["loss"]), float(self.loss())
        if abs(own - learners) > 1e-5 * max(1.0, abs(learners)):
            raise AssertionError(f"the plain update's loss {own} is not the learner's "
                                 f"{learners}: it would time other arithmetic")

    def loss(self):
        """The double-Q Huber TD loss of the minibatch (a scalar tensor)."""
        import torch

        with torch.no_grad():
            best = self.network(*self.next_inputs).argmax(-1, keepdim=True)
            next_value = self.target(*self.next_inputs).gather(-1, best).squeeze(-1)
            next_value = next_value.sum(-1) if self.joint else next_value
            value_target = self.reward + self.gamma * self.alive * next_value
        value = self.network(*self.inputs).gather(-1, self.action).squeeze(-1)
        value = value.sum(-1) if self.joint else value
        return torch.nn.functional.smooth_l1_loss(value, value_target)

    def __call__(self) -> None:
        import torch

        from marl_arm.trainers.algorithms.q_learning import GRADIENT_CLIP_NORM

        self.optimizer.zero_grad()
        self.loss().backward()
        torch.nn.utils.clip_grad_norm_(self.parameters, GRADIENT_CLIP_NORM)
        self.optimizer.step()
        self.updates += 1
        if self.updates % self.period == 0:
            self.target.load_state_dict(self.network.state_dict())


def learner(algo: str, out: str):
    """(agent, optimizer, minibatch): `algo`'s learner at the training defaults as a run builds
    it (run directory `out`), its fused Adam, and a minibatch of its buffer, filled from
    `ROLLOUT_STEPS` steps of its envs under its collection policy."""
    import torch

    from marl_arm.trainers import TrainConfig
    from marl_arm.trainers.batched_env import ArmGraspBatchEnv
    from marl_arm.trainers.trainer import build_agent, use_torch_threads

    config = TrainConfig.from_options(algo=algo, out=out)
    use_torch_threads(config)
    torch.manual_seed(0)
    agent = build_agent(config)
    env = ArmGraspBatchEnv(config.face, config.env, list(range(config.num_envs)),
                           with_state=agent.collects_state(config))
    data = env.rollout(ROLLOUT_STEPS, agent.collector_policy, break_when_any_done=False)
    env.close()
    agent.buffer.extend(agent.process_batch(data).reshape(-1))
    optimizer = torch.optim.Adam(agent.loss.parameters(), lr=config.lr, fused=True)
    return agent, optimizer, agent.buffer.sample()


def measure(algo: str, rounds: int) -> dict:
    """Median milliseconds of each of `ROWS` for `algo` (one of `ALGOS`) over `rounds`
    interleaved rounds."""
    with tempfile.TemporaryDirectory() as scratch:
        agent, optimizer, minibatch = learner(algo, scratch)
        functions = {"learner": lambda: agent.update(minibatch, optimizer),
                     "plain torch": PlainUpdate(agent, optimizer, minibatch),
                     "sample": agent.buffer.sample}
        for function in functions.values():  # warm-up
            function()
        times: dict = {row: [] for row in ROWS}
        for _ in range(rounds):
            for row, function in functions.items():
                start = time.perf_counter()
                function()
                times[row].append(1000 * (time.perf_counter() - start))
    return {"algo": algo, "batch_size": agent.config.batch_size,
            **{f"{row} ms": statistics.median(values) for row, values in times.items()}}


def markdown(record: dict) -> str:
    lines = ["# What TorchRL's loss module adds to a Q-learning update (state)", "",
             f"`{record['command']}` on {record['machine']['cpu']} "
             f"({record['machine']['usable_cores']} cores), commit `{record['git_commit']}`, "
             f"{record['utc']}, torch {record['versions']['torch']}, torchrl "
             f"{record['versions']['torchrl']}, one thread, {record['rounds']} interleaved "
             f"rounds (medians). {record['note']}".rstrip(), "",
             "| algo | batch | learner ms | plain torch ms | learner / plain | sample ms |",
             "|---|---|---|---|---|---|"]
    for row in record["rows"]:
        lines.append(f"| {row['algo']} | {row['batch_size']} | {row['learner ms']:.2f} | "
                     f"{row['plain torch ms']:.2f} | "
                     f"{row['learner ms'] / row['plain torch ms']:.2f}x | "
                     f"{row['sample ms']:.2f} |")
    return "\n".join(lines) + "\n"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--algos", nargs="+", choices=ALGOS, default=list(ALGOS))
    parser.add_argument("--rounds", type=int, default=300)
    parser.add_argument("--note", default="", help="what else ran on the machine")
    parser.add_argument("--out", default="results/speed/loss_overhead",
                        help="folder for the results")
    args = parser.parse_args()
    if args.rounds < 1:
        parser.error(f"--rounds must be a positive integer, got {args.rounds}")
    from marl_arm.atomic import write_record
    from marl_arm.provenance import provenance

    rows = [measure(algo, args.rounds) for algo in args.algos]
    record = {"command": "python " + " ".join(sys.argv), "rounds": args.rounds,
              "note": args.note, "rows": rows, **provenance()}
    write_record(args.out, "loss_overhead", record, markdown(record))
    print(markdown(record))


if __name__ == "__main__":
    main()
