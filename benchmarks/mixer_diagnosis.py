"""Where a trained VDN or QMIX run's greedy team goes wrong: per joint, how often each action is
taken, how far apart its Q-values are, and how much the mixer passes on to it.

    python benchmarks/mixer_diagnosis.py RUN_DIR [RUN_DIR ...] [--episodes 20]

For each run (a `marl-arm train --algo vdn|qmix` directory with a checkpoint): greedy episodes
from the evaluation seeds; per joint the share of steps at each action (0: down, 1: hold, 2: up
for 3 actions), the median spread of its Q-values over actions (max - min), and the median
`dQ_tot / dQ_i` of the mixer at the chosen values (1 for VDN's sum); then the median of the
mixer's `Q_tot` at the start of an episode against the discounted return the episode earned.
"""
from __future__ import annotations

import argparse
import json

import numpy as np
import torch
from tensordict import TensorDict

from marl_arm.envs.arm_grasp import ArmGraspEnv
from marl_arm.trainers.faces import LearnedPolicy
from marl_arm.trainers.trainer import load_trained


def diagnose(run_dir: str, episodes: int) -> dict:
    config, agent = load_trained(run_dir)
    env = ArmGraspEnv(**vars(config.env))
    policy = LearnedPolicy(agent.policy, agent.keys, config.face)
    loss = agent.loss
    actions, spreads, slopes, starts, returns, successes = [], [], [], [], [], []
    for seed in range(config.eval_seed, config.eval_seed + episodes):
        observations, _ = env.reset(seed=seed)
        rewards, first = [], True
        while env.agents:
            inputs = policy._inputs(env, observations)
            with torch.no_grad():
                out = agent.policy(inputs.clone())
            values = out.get(agent.action_value_key)  # [m, n_actions]
            chosen = values.max(-1, keepdim=True).values.clone().requires_grad_(True)
            mixer_in = TensorDict({agent.chosen_value_key: chosen, "state": inputs["state"]},
                                  batch_size=[])
            with loss.mixer_network_params.to_module(loss.mixer_network):
                total = loss.mixer_network(mixer_in)["chosen_action_value"].sum()
            (slope,) = torch.autograd.grad(total, chosen)
            actions.append(values.argmax(-1).numpy())
            spreads.append((values.max(-1).values - values.min(-1).values).numpy())
            slopes.append(slope.squeeze(-1).numpy())
            if first:
                starts.append(float(total))
                first = False
            observations, reward, _, _, infos = env.step(policy.act(env, observations))
            rewards.append(float(np.mean(list(reward.values()))))
        returns.append(float(sum(r * config.gamma ** k for k, r in enumerate(rewards))))
        successes.append(bool(infos[env.possible_agents[0]]["is_success"]))
    env.close()
    actions, n_actions = np.array(actions), config.env.actions_per_joint
    return {"run": run_dir, "algo": config.algo, "seed": config.seed,
            "success": float(np.mean(successes)),
            "action_share": [[round(float(np.mean(actions[:, j] == a)), 2)
                              for a in range(n_actions)] for j in range(actions.shape[1])],
            "q_spread": np.round(np.median(spreads, axis=0), 3).tolist(),
            "mixer_slope": np.round(np.median(slopes, axis=0), 3).tolist(),
            "q_tot_at_start": round(float(np.median(starts)), 3),
            "return_earned": round(float(np.median(returns)), 3)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("runs", nargs="+")
    parser.add_argument("--episodes", type=int, default=20)
    args = parser.parse_args()
    for run in args.runs:
        print(json.dumps(diagnose(run, args.episodes)))


if __name__ == "__main__":
    main()
