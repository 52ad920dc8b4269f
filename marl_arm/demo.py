"""`marl-arm demo`: the three reference controllers on seeded episodes, a table and a filmstrip."""
from __future__ import annotations

import math
import os
from dataclasses import dataclass, field

from tqdm import tqdm

from marl_arm.atomic import write_json_atomic
from marl_arm.envs.arm_grasp import ArmGraspEnv
from marl_arm.filmstrip import outcome, record_episode, save_filmstrip
from marl_arm.provenance import provenance


@dataclass(frozen=True)
class DemoConfig:
    """What `marl-arm demo` runs."""

    episodes: int = field(default=20, metadata={"help": "episodes per controller"})
    object_set: str = field(default="cube", metadata={"help": "train, test or cube"})
    num_joints: int = field(default=3, metadata={"help": "agents, one per joint (2..7)"})
    seed: int = field(default=10_000, metadata={"help": "seed of the first episode"})
    out: str = field(default="runs/demo", metadata={"help": "folder for summary and filmstrip"})

    def __post_init__(self):
        if self.episodes < 1:
            raise ValueError(f"episodes must be at least 1, got {self.episodes}")
        if self.seed < 0:  # episodes are seeded seed, seed + 1, ...: numpy takes none below 0
            raise ValueError(f"seed must be a non-negative integer, got {self.seed}")


def run_demo(config: DemoConfig) -> dict:
    """Evaluate random, preset and scripted controllers; print a table; save JSON and a PNG."""
    from baselines import POLICIES, evaluate_policy

    env = ArmGraspEnv(obs_type="state", object_set=config.object_set,
                      num_joints=config.num_joints)
    seeds = range(config.seed, config.seed + config.episodes)
    rows = {}
    for name in tqdm(POLICIES, desc="controllers", unit="controller"):
        stats = evaluate_policy(POLICIES[name](), env, seeds)
        low, high = stats.wilson_interval()
        rows[name] = {"success_rate": stats.success_rate, "ci95": [low, high],
                      "mean_success_steps": stats.mean_success_steps,
                      "seconds_per_episode": stats.seconds / config.episodes}
    last_seed = config.seed + config.episodes - 1
    print(f"\n{config.episodes} episodes on object_set={config.object_set!r}, "
          f"num_joints={config.num_joints}, seeds {config.seed}..{last_seed}")
    print(f"{'controller':<10} {'success':>8} {'95% CI':>14} {'steps':>6}")
    for name, row in rows.items():
        steps = row["mean_success_steps"]  # NaN when nothing succeeded
        print(f"{name:<10} {row['success_rate']:>8.2f} {'[%.2f, %.2f]' % tuple(row['ci95']):>14} "
              f"{'-' if math.isnan(steps) else f'{steps:.1f}':>6}")
    filmstrip = film_scripted(config, os.path.join(config.out, "scripted_episode.png"))
    summary = {"config": vars(config), "controllers": rows, **provenance()}
    write_json_atomic(os.path.join(config.out, "summary.json"), summary)
    print(f"saved {filmstrip} and {os.path.join(config.out, 'summary.json')}")
    return summary


def film_scripted(config: DemoConfig, path: str) -> str:
    """One scripted episode as a row of 128x128 camera frames, saved as a PNG."""
    from baselines import ScriptedIKPolicy

    env = ArmGraspEnv(obs_type="pixels", object_set=config.object_set, image_size=128,
                      num_joints=config.num_joints)
    try:
        frames, info = record_episode(env, ScriptedIKPolicy(), config.seed)
    finally:
        env.close()
    return save_filmstrip(
        frames, env.config, path,
        f"scripted controller, seed {config.seed}: {outcome(info, len(frames) - 1)}", columns=8)
