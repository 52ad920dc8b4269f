"""How a trained run's held-out episodes end: lifted, grasped beside the object, or timed out.

Runs the run's deterministic policy on `--episodes` episodes seeded from its evaluation seed and
sorts them by outcome, with each group's steps, the horizontal distance from the grasp point to
the nearest object at the last observation before the episode ended (cm; the final action then
moves the gripper once more, up to about 2 cm at this arm's reach, before the grasp starts),
and that distance at the start. It tells a policy that cannot see where the object is (grasps far
off) from one that does not dare (timeouts).

    python benchmarks/episode_endings.py runs/my-pixel-run --episodes 100
"""
from __future__ import annotations

import argparse

import numpy as np

from marl_arm.envs.arm_grasp import ArmGraspEnv
from marl_arm.trainers.faces import LearnedPolicy
from marl_arm.trainers.trainer import load_trained


def horizontal_distance_cm(env: ArmGraspEnv) -> float:
    """Grasp point to the nearest object, in the tray's plane, cm."""
    objects = env.scene.object_positions()[:, :2]
    return 100 * float(np.linalg.norm(objects - env.scene.arm.grasp_point()[:2], axis=1).min())


def episode_endings(run_dir: str, episodes: int) -> list[dict]:
    """One dict per episode: success, grasp_attempted, steps, start_cm, last_cm."""
    config, agent = load_trained(run_dir)
    env = ArmGraspEnv(**vars(config.env))
    policy = LearnedPolicy(agent.policy, agent.keys, config.face)
    endings = []
    for seed in range(config.eval_seed, config.eval_seed + episodes):
        observations, _ = env.reset(seed=seed)
        start_cm = last_cm = horizontal_distance_cm(env)
        steps = 0
        while env.agents:
            last_cm = horizontal_distance_cm(env)
            observations, _, _, _, infos = env.step(policy.act(env, observations))
            steps += 1
        info = infos[env.possible_agents[0]]
        endings.append({"success": bool(info["is_success"]),
                        "grasp_attempted": bool(info["grasp_attempted"]), "steps": steps,
                        "start_cm": start_cm, "last_cm": last_cm})
    env.close()
    return endings


def summary_lines(endings: list[dict]) -> list[str]:
    groups = {"lifted": [e for e in endings if e["success"]],
              "grasped and missed": [e for e in endings
                                     if e["grasp_attempted"] and not e["success"]],
              "timed out": [e for e in endings if not e["grasp_attempted"]]}
    lines = ["| ending | episodes | steps (mean) | last distance cm (median, range) "
             "| start distance cm (median) |", "|---|---|---|---|---|"]
    for name, group in groups.items():
        if not group:
            lines.append(f"| {name} | 0 | – | – | – |")
            continue
        last = np.array([e["last_cm"] for e in group])
        lines.append(f"| {name} | {len(group)} | {np.mean([e['steps'] for e in group]):.1f} | "
                     f"{np.median(last):.1f} ({last.min():.1f}-{last.max():.1f}) | "
                     f"{np.median([e['start_cm'] for e in group]):.1f} |")
    return lines


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run_dir", help="a finished or checkpointed `marl-arm train` run")
    parser.add_argument("--episodes", type=int, default=100, help="held-out episodes")
    args = parser.parse_args()
    if args.episodes < 1:
        parser.error(f"--episodes must be at least 1, got {args.episodes}")
    print("\n".join(summary_lines(episode_endings(args.run_dir, args.episodes))))


if __name__ == "__main__":
    main()
