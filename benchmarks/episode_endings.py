"""How a trained run's held-out episodes end: lifted, grasped beside the object, or timed out.

Runs the run's deterministic policy on `--episodes` episodes seeded from its evaluation seed and
sorts them by outcome, with each group's steps, the horizontal distance from the grasp point to
the nearest object at the last observation before the episode ended (cm; the final action then
moves the gripper once more, up to about 2 cm at this arm's reach, before the grasp starts),
that distance at the start, and the mean of that last offset (object minus grasp point) along
the tray's x axis (from the arm's base toward the camera) and its y axis: a miss that is biased
along x, the camera's line of sight, is one the image's perspective can explain. It tells a
policy that cannot see where the object is (grasps far off) from one that does not dare
(timeouts).

It also sorts the episodes by the object's height (its bounding box at rest) and, with
`--against-scripted`, runs the scripted controller, which reads the object's pose, on the same
episodes: a failure on an object the controller lifts is the learner's, not the object's.

    python benchmarks/episode_endings.py runs/my-pixel-run --episodes 100 --against-scripted
"""
from __future__ import annotations

import argparse

import numpy as np

from baselines.policies import ScriptedIKPolicy
from marl_arm.envs.arm_grasp import ArmGraspEnv
from marl_arm.trainers.faces import LearnedPolicy
from marl_arm.trainers.trainer import load_trained

# Object height classes, cm (bounding box at rest): flat, medium, tall.
HEIGHT_BINS_CM = ((0.0, 5.0), (5.0, 10.0), (10.0, np.inf))


def nearest_offset_cm(env: ArmGraspEnv) -> np.ndarray:
    """The nearest object minus the grasp point, in the tray's plane (x, y), cm, shape (2,)."""
    offsets = env.scene.object_positions()[:, :2] - env.scene.arm.grasp_point()[:2]
    return 100 * offsets[np.argmin(np.linalg.norm(offsets, axis=1))]


def first_object(env: ArmGraspEnv) -> tuple[str, float]:
    """The URDF's robot name of the episode's first object (e.g. "blob812") and its bounding
    box's height at rest, cm."""
    return env.scene.object_names()[0], 100 * float(env.scene.object_sizes_m()[0, 2])


def run_episode(env: ArmGraspEnv, policy, seed: int) -> dict:
    """One episode of `policy` (anything with `act(env, observations)`): success,
    grasp_attempted, steps, start_cm, last_cm, last_offset_cm ((x, y), `nearest_offset_cm` at
    the last observation), object, height_cm."""
    observations, _ = env.reset(seed=seed)
    name, height_cm = first_object(env)
    start_cm = float(np.linalg.norm(nearest_offset_cm(env)))
    steps = 0
    while env.agents:
        last_offset_cm = nearest_offset_cm(env)
        observations, _, _, _, infos = env.step(policy.act(env, observations))
        steps += 1
    info = infos[env.possible_agents[0]]
    return {"success": bool(info["is_success"]), "grasp_attempted": bool(info["grasp_attempted"]),
            "steps": steps, "start_cm": start_cm,
            "last_cm": float(np.linalg.norm(last_offset_cm)),
            "last_offset_cm": tuple(float(v) for v in last_offset_cm), "object": name,
            "height_cm": height_cm}


def episode_endings(run_dir: str, episodes: int, against_scripted: bool = False) -> list[dict]:
    """One dict per episode (`run_episode`'s keys; with `against_scripted`, also
    `scripted_success`: whether the scripted controller lifts the object of the same seed)."""
    config, agent = load_trained(run_dir)
    env = ArmGraspEnv(**vars(config.env))
    policy = LearnedPolicy(agent.policy, agent.keys, config.face)
    endings = []
    for seed in range(config.eval_seed, config.eval_seed + episodes):
        ending = run_episode(env, policy, seed)
        if against_scripted:
            ending["scripted_success"] = run_episode(env, ScriptedIKPolicy(), seed)["success"]
        endings.append(ending)
    env.close()
    return endings


def summary_lines(endings: list[dict]) -> list[str]:
    """Markdown: the endings table, then success by object height (and the scripted
    controller's beside it where `endings` have it)."""
    groups = {"lifted": [e for e in endings if e["success"]],
              "grasped and missed": [e for e in endings
                                     if e["grasp_attempted"] and not e["success"]],
              "timed out": [e for e in endings if not e["grasp_attempted"]]}
    lines = ["| ending | episodes | steps (mean) | last distance cm (median, range) "
             "| last offset cm, x toward the camera, y (mean) | start distance cm (median) |",
             "|---|---|---|---|---|---|"]
    for name, group in groups.items():
        if not group:
            lines.append(f"| {name} | 0 | – | – | – | – |")
            continue
        last = np.array([e["last_cm"] for e in group])
        dx, dy = np.mean([e["last_offset_cm"] for e in group], axis=0)
        lines.append(f"| {name} | {len(group)} | {np.mean([e['steps'] for e in group]):.1f} | "
                     f"{np.median(last):.1f} ({last.min():.1f}-{last.max():.1f}) | "
                     f"{dx:+.1f}, {dy:+.1f} | "
                     f"{np.median([e['start_cm'] for e in group]):.1f} |")
    return lines + [""] + height_lines(endings)


def height_lines(endings: list[dict]) -> list[str]:
    """Markdown: episodes and success by the object's height class."""
    scripted = all("scripted_success" in e for e in endings)
    columns = ["object height", "episodes", "success"] + (["scripted success"] if scripted else [])
    lines = ["| " + " | ".join(columns) + " |", "|---" * len(columns) + "|"]
    for low, high in HEIGHT_BINS_CM:
        group = [e for e in endings if low <= e["height_cm"] < high]
        label = f"{low:.0f}-{high:.0f} cm" if np.isfinite(high) else f">= {low:.0f} cm"
        rates = [f"{np.mean([e[k] for e in group]):.2f}" if group else "–"
                 for k in ("success",) + (("scripted_success",) if scripted else ())]
        lines.append(f"| {label} | {len(group)} | " + " | ".join(rates) + " |")
    unread = sum(not np.isfinite(e["height_cm"]) for e in endings)
    if unread:  # seen once, in one process of five on one checkpoint (decisions.md)
        lines += ["", f"{unread} episodes' object heights were not finite: in no class above."]
    if scripted:
        failures = [e for e in endings if not e["success"]]
        lifted = sum(e["scripted_success"] for e in failures)
        lines += ["", f"The scripted controller lifts {lifted} of the learner's {len(failures)} "
                      "failures on the same episodes."]
    return lines


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run_dir", help="a finished or checkpointed `marl-arm train` run")
    parser.add_argument("--episodes", type=int, default=100, help="held-out episodes")
    parser.add_argument("--against-scripted", action="store_true",
                        help="also run the scripted controller on the same episodes")
    args = parser.parse_args()
    if args.episodes < 1:
        parser.error(f"--episodes must be at least 1, got {args.episodes}")
    endings = episode_endings(args.run_dir, args.episodes, args.against_scripted)
    print("\n".join(summary_lines(endings)))


if __name__ == "__main__":
    main()
