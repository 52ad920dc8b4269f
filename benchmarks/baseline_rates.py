"""Success rate of the reference controllers on every object set, through the per-joint actions.

    python benchmarks/baseline_rates.py --episodes 50       # writes results/baselines/
    python benchmarks/baseline_rates.py --episodes 50 --robot panda --out results/baselines/panda

Each controller runs one episode per seed (`--seed` onwards) on `obs_type="state"` with the
env's defaults otherwise; the table gives the success rate with its 95% Wilson interval and the
average steps of the successful episodes.
"""
from __future__ import annotations

import argparse
import sys

from tqdm import tqdm

from baselines import POLICIES, evaluate_policy
from marl_arm.atomic import write_record
from marl_arm.envs.arm_grasp import ArmGraspEnv
from marl_arm.provenance import provenance
from marl_arm.robots import ROBOTS

OBJECT_SETS = ("cube", "train", "test")


def baseline_rows(episodes: int, seed: int, num_joints: int, robot: str = "kuka") -> list[dict]:
    """One row per (object set, controller), on the arm `robot`."""
    rows = []
    grid = [(s, p) for s in OBJECT_SETS for p in POLICIES]
    for object_set, name in tqdm(grid, desc="baselines", unit="run"):
        env = ArmGraspEnv(robot=robot, obs_type="state", object_set=object_set,
                          num_joints=num_joints)
        stats = evaluate_policy(POLICIES[name](), env, range(seed, seed + episodes))
        low, high = stats.wilson_interval()
        rows.append({"object_set": object_set, "controller": name, "episodes": episodes,
                     "success_rate": stats.success_rate, "ci95": [low, high],
                     "mean_success_steps": stats.mean_success_steps,
                     "seconds": stats.seconds})
        env.close()
    return rows


def markdown(record: dict) -> str:
    lines = ["| objects | controller | success | 95% CI | steps (successes) |",
             "|---|---|---|---|---|"]
    for r in record["rows"]:
        lines.append(f"| {r['object_set']} | {r['controller']} | {r['success_rate']:.2f} | "
                     f"[{r['ci95'][0]:.2f}, {r['ci95'][1]:.2f}] | {r['mean_success_steps']:.1f} |")
    return "\n".join(lines) + "\n"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=50, help="episodes per controller and set")
    parser.add_argument("--seed", type=int, default=1000, help="seed of the first episode")
    parser.add_argument("--num-joints", type=int, default=3, help="agents, one per joint")
    parser.add_argument("--robot", default="kuka", choices=sorted(ROBOTS), help="the arm")
    parser.add_argument("--out", default="results/baselines", help="folder for the results")
    args = parser.parse_args()
    record = {"command": "python " + " ".join(sys.argv), "seeds": [args.seed,
              args.seed + args.episodes - 1], "num_joints": args.num_joints, "robot": args.robot,
              "rows": baseline_rows(args.episodes, args.seed, args.num_joints, args.robot),
              **provenance()}
    table = markdown(record)
    write_record(args.out, "baseline_rates", record,
                 f"# Reference controllers ({args.robot})\n\n`{record['command']}`, seeds "
                 f"{record['seeds'][0]}..{record['seeds'][1]}, "
                 f"commit `{record['git_commit']}`, {record['utc']}.\n\n{table}")
    print(table)


if __name__ == "__main__":
    main()
