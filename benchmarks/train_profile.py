"""Where a training run's wall clock goes: the per-frame cost split of training.

    python benchmarks/train_profile.py --algos dqn ppo vdn mappo --frames 3000   # results/speed/

Each algorithm trains `--frames` frames with the training defaults (state, cube, one collector
in this process, the default update ratio, or a Q-learner at each of `--ratios`: `12x256` is 12
updates of 256 per collected batch) while timers wrap the real code at its seams:

| part | what is timed |
|---|---|
| env | `ArmGraspEnv.step` and `reset` of the training envs (the simulator and its render) |
| policy | the collection policy's forward, one call for all envs' step (with exploration) |
| learn | the algorithm's `process_batch` and `learn` (sampling, loss, backward, optimiser) |
| collector starts | building a collector at each checkpoint segment |
| checkpoint | writing the checkpoint (with the replay buffer) |
| evaluation | the periodic evaluations (their env steps included) |
| rest | everything else: the collector's and tensordict's own work, logging, the progress bar |

The env's share is over the wall clock without the evaluations, the goal of the throughput work
being that the env dominates it. Each row trains in a fresh process. With `--baseline-tree` (a
checkout of another commit, say in a git worktree) every row runs on that code too, right after
this code's, and the table gives this code's frames/s over the baseline's; the baseline runs at
its own defaults (`num_envs` only where it has the option).
"""
from __future__ import annotations

import argparse
import contextlib
import dataclasses
import functools
import itertools
import json
import os
import subprocess
import sys
import tempfile
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
PARTS = ("env", "policy", "learn", "collector starts", "checkpoint", "evaluation", "rest")


class Timers:
    """Seconds spent per part; env time inside an evaluation counts to the evaluation only."""

    def __init__(self):
        self.seconds = dict.fromkeys(PARTS, 0.0)
        self.evaluating = False

    def wrap(self, part: str, function):
        @functools.wraps(function)
        def timed(*args, **kwargs):
            if part == "env" and self.evaluating:
                return function(*args, **kwargs)
            start = time.perf_counter()
            if part == "evaluation":
                self.evaluating = True
            try:
                return function(*args, **kwargs)
            finally:
                self.evaluating = self.evaluating and part != "evaluation"
                self.seconds[part] += time.perf_counter() - start
        return timed


@contextlib.contextmanager
def patched(owner, name: str, replacement):
    original = getattr(owner, name)
    setattr(owner, name, replacement)
    try:
        yield
    finally:
        setattr(owner, name, original)


def parse_ratio(ratio: str) -> tuple[int, int]:
    """"25x128" -> (25, 128): a Q-learner's updates per collected batch and minibatch size."""
    try:
        updates, batch = (int(part) for part in ratio.split("x"))
    except ValueError:
        raise ValueError(f"--ratios wants UPDATESxBATCH such as 25x128, got {ratio!r}") from None
    if updates < 1 or batch < 1:
        raise ValueError(f"--ratios wants positive numbers, got {ratio!r}")
    return updates, batch


def has_update_ratio(algo: str) -> bool:
    """Whether `algo`'s config has `updates_per_batch` (the Q-learners; not the PPO family)."""
    from marl_arm.trainers.algorithms import get_algorithm

    return any(f.name == "updates_per_batch"
               for f in dataclasses.fields(get_algorithm(algo).config_class))


def profile(algo: str, frames: int, torch_threads: int, num_envs: int | None, out: str,
            obs_type: str = "state", precision: str = "float32",
            ratio: str | None = None) -> dict:
    """Train `algo` for `frames` frames with the seams timed; the split in seconds. Imports the
    `marl_arm` first on `sys.path` (this tree's, or a baseline's). `ratio` ("25x128"): a
    Q-learner's updates per batch and minibatch size, in place of its defaults."""
    import marl_arm.trainers.trainer as trainer_module
    from marl_arm.envs.arm_grasp import ArmGraspEnv
    from marl_arm.trainers import TrainConfig, Trainer

    timers = Timers()
    options = dict(algo=algo, frames=frames, eval_every=frames // 2, eval_episodes=10,
                   torch_threads=torch_threads, out=out)
    if obs_type == "pixels":  # the small CNN on the 64x64 image
        options.update(obs_type="pixels", model="cnn")
    if precision != "float32":  # an older baseline tree may not have the option
        options["precision"] = precision
    if num_envs is not None:
        options["num_envs"] = num_envs
    if ratio is not None:
        options["updates_per_batch"], options["batch_size"] = parse_ratio(ratio)
    config = TrainConfig.from_options(**options)
    with contextlib.ExitStack() as stack:
        for name in ("step", "reset"):
            stack.enter_context(patched(ArmGraspEnv, name,
                                        timers.wrap("env", getattr(ArmGraspEnv, name))))
        stack.enter_context(patched(Trainer, "evaluate", timers.wrap("evaluation",
                                                                     Trainer.evaluate)))
        stack.enter_context(patched(Trainer, "_make_collector",
                                    timers.wrap("collector starts", Trainer._make_collector)))
        stack.enter_context(patched(trainer_module, "save_checkpoint",
                                    timers.wrap("checkpoint", trainer_module.save_checkpoint)))
        trainer = Trainer(config)
        timers.seconds = dict.fromkeys(PARTS, 0.0)  # the state statistics' rollout is set-up
        agent = trainer.agent
        policy = agent.collector_policy
        policy.forward = timers.wrap("policy", policy.forward)
        agent.process_batch = timers.wrap("learn", agent.process_batch)
        agent.learn = timers.wrap("learn", agent.learn)
        start = time.perf_counter()
        trainer.run()
        total = time.perf_counter() - start
    timers.seconds["rest"] = total - sum(timers.seconds.values())
    return {"algo": algo, "num_envs": getattr(config, "num_envs", 1), "precision": precision,
            "ratio": ratio, "frames": trainer.counters["frames"],
            "updates": trainer.counters["updates"], "total_s": round(total, 2),
            "seconds": {k: round(v, 3) for k, v in timers.seconds.items()}}


def env_share(row: dict) -> float:
    """The env's share of the wall clock without the evaluations."""
    seconds = row["seconds"]
    return seconds["env"] / (row["total_s"] - seconds["evaluation"])


def markdown(record: dict) -> str:
    lines = ["# Training cost split", "",
             f"`{record['command']}` on {record['machine']['cpu']} "
             f"({record['machine']['usable_cores']} cores), commit `{record['git_commit']}`, "
             f"{record['utc']}, torch threads {record['torch_threads']}. "
             f"{record['note']}".rstrip(), "",
             f"Milliseconds per training frame ({record.get('obs_type', 'state')}, cube, one "
             "collector process of `envs` envs, "
             "default update ratio: "
             "25 updates of 128 per 200 frames, one every 8 frames, for the Q-learners; 4 "
             "epochs of 128-frame minibatches per 200 frames for PPO):", "",
             "| code | algo | envs | precision | updates x batch | frames/s | "
             + " | ".join(PARTS) + " | env share (no eval) | frames/s vs reference |",
             "|---" * (len(PARTS) + 8) + "|"]
    for row in record["rows"]:
        per_frame = [1000 * row["seconds"][p] / row["frames"] for p in PARTS]
        fps = row["frames"] / row["total_s"]
        before = _reference(row, record["rows"])
        ratio = f"{fps / (before['frames'] / before['total_s']):.2f}x" if before else ""
        lines.append(f"| {row['code']} | {row['algo']} | {row['num_envs']} | "
                     f"{row.get('precision', 'float32')} | {row.get('ratio') or 'default'} | "
                     f"{fps:.1f} | "
                     + " | ".join(f"{v:.2f}" for v in per_frame)
                     + f" | {env_share(row):.0%} | {ratio} |")
    lines += ["", "frames/s vs reference: this code's row over the baseline tree's row of the "
                  "same algorithm, a bfloat16 row over the float32 row of the same algorithm "
                  "and envs, or a row at another update ratio over the first ratio's row of "
                  "the same algorithm, envs and precision."]
    return "\n".join(lines) + "\n"


def _reference(row: dict, rows: list[dict]) -> dict | None:
    """The row `row` is compared with: the baseline tree's of its algorithm for a float32 row of
    this code, the float32 row of its algorithm and envs for a bfloat16 one; None otherwise."""
    if row["code"] != "this":
        return None
    ratios = [r.get("ratio") for r in rows if r["code"] == "this" and r["algo"] == row["algo"]]
    if row.get("ratio") is not None and row["ratio"] != ratios[0]:
        return next(r for r in rows if r["code"] == "this" and r["algo"] == row["algo"]
                    and r["num_envs"] == row["num_envs"] and r.get("ratio") == ratios[0]
                    and r.get("precision", "float32") == row.get("precision", "float32"))
    if row.get("precision", "float32") != "float32":
        return next((r for r in rows if r["code"] == "this" and r["algo"] == row["algo"]
                     and r["num_envs"] == row["num_envs"]
                     and r.get("precision", "float32") == "float32"), None)
    return next((r for r in rows if r["code"] != "this" and r["algo"] == row["algo"]), None)


def _profile_in_a_process(code_root: str, algo: str, frames: int, torch_threads: int,
                          num_envs: int | None, obs_type: str,
                          precision: str = "float32", ratio: str | None = None) -> dict:
    """`profile` in a fresh process importing the `marl_arm` of `code_root`."""
    command = [sys.executable, os.path.abspath(__file__), "--one", algo, "--frames", str(frames),
               "--torch-threads", str(torch_threads), "--code-root", code_root,
               "--obs-type", obs_type, "--precisions", precision]
    if num_envs is not None:
        command += ["--num-envs", str(num_envs)]
    if ratio is not None:
        command += ["--ratios", ratio]
    result = subprocess.run(command, capture_output=True, text=True, check=False)
    if result.returncode:
        raise RuntimeError(f"profiling {algo} on {code_root} failed:\n{result.stderr[-3000:]}")
    return json.loads(result.stdout.strip().splitlines()[-1])


def _commit_of(tree: str) -> str:
    return subprocess.run(["git", "rev-parse", "HEAD"], cwd=tree, capture_output=True,
                          text=True, check=True).stdout.strip()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--algos", nargs="+", default=["dqn", "ppo", "vdn", "mappo"])
    parser.add_argument("--frames", type=int, default=3000, help="frames per algorithm")
    parser.add_argument("--num-envs", type=int, nargs="+", default=None,
                        help="the runs' num_envs option, each algorithm once per value "
                             "(default: the training default)")
    parser.add_argument("--baseline-tree", default=None,
                        help="a checkout of another commit to profile after each row")
    parser.add_argument("--obs-type", choices=("state", "pixels"), default="state",
                        help="state (the MLP) or pixels (the small CNN, 64x64)")
    parser.add_argument("--precisions", nargs="+", choices=("float32", "bfloat16"),
                        default=["float32"],
                        help="the image encoder's precision option, each algorithm once per "
                             "value (pixels)")
    parser.add_argument("--ratios", nargs="+", default=None,
                        help="Q-learners' updates per batch x minibatch size (e.g. 25x128 "
                             "12x256), each Q-learner once per value (default: its defaults)")
    parser.add_argument("--note", default="", help="what else ran on the machine")
    parser.add_argument("--torch-threads", type=int, default=1,
                        help="the runs' torch_threads option (0: torch's default)")
    parser.add_argument("--out", default="results/speed", help="folder for the results")
    parser.add_argument("--one", default=None, help=argparse.SUPPRESS)  # a child process's row
    parser.add_argument("--code-root", default=ROOT, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.one:
        sys.path.insert(0, args.code_root)
        with tempfile.TemporaryDirectory() as scratch:
            row = profile(args.one, args.frames, args.torch_threads,
                          args.num_envs[0] if args.num_envs else None,
                          os.path.join(scratch, "run"), args.obs_type, args.precisions[0],
                          args.ratios[0] if args.ratios else None)
        print(json.dumps({**row, "obs_type": args.obs_type}))
        return
    sys.path.insert(0, ROOT)
    from marl_arm.atomic import write_record
    from marl_arm.provenance import provenance

    for ratio in args.ratios or []:
        try:
            parse_ratio(ratio)
        except ValueError as error:
            parser.error(str(error))
    rows = []
    for algo in args.algos:
        ratios = args.ratios if args.ratios and has_update_ratio(algo) else [None]
        for num_envs, precision, ratio in itertools.product(args.num_envs or [None],
                                                             args.precisions, ratios):
            row = _profile_in_a_process(ROOT, algo, args.frames, args.torch_threads,
                                        num_envs, args.obs_type, precision, ratio)
            rows.append({"code": "this", **row})
            print(rows[-1], flush=True)
        if args.baseline_tree:
            tree = os.path.abspath(args.baseline_tree)
            row = _profile_in_a_process(tree, algo, args.frames, args.torch_threads, None,
                                        args.obs_type)
            rows.append({"code": _commit_of(tree)[:12], **row})
            print(rows[-1], flush=True)
    record = {"command": "python " + " ".join(sys.argv), "rows": rows, "note": args.note,
              "torch_threads": args.torch_threads, **provenance()}
    name = "train_profile" if args.obs_type == "state" else f"train_profile_{args.obs_type}"
    record["obs_type"] = args.obs_type
    write_record(args.out, name, record, markdown(record))
    print(markdown(record))


if __name__ == "__main__":
    main()
