"""How often the automatic grasp lifts an object when the gripper is put over it.

For each trial: reset the scene (seeded), teleport the arm with the reduced-chain IK so that the
grasp point is `--offset-m` (uniform in a disc) from the object's centre at the trigger height,
run `attempt_grasp` (its lift stops at the task's lift goal, `--success-m`, as in the env), and
count a success when the object rose at least `--success-m`.

    python benchmarks/grasp_reliability.py --object-set cube --trials 100 --offset-m 0.02
    python benchmarks/grasp_reliability.py --robot panda
    python benchmarks/grasp_reliability.py --object-set train --offset-m 0 \
        --out results/baselines/grasp_reliability/kuka-train.json   # recorded with provenance
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import time

import numpy as np

from marl_arm.robots import ROBOTS
from marl_arm.sim.grasp import attempt_grasp
from marl_arm.sim.scene import ArmScene, SceneSpec
from marl_arm.tasks.grasp import TRIGGER_HEIGHT_M, GraspTask


def place_over_object(scene: ArmScene, rng: np.random.Generator, offset_m: float) -> None:
    """Teleport the arm so the grasp point is within `offset_m` of the object, at trigger height."""
    radius, angle = offset_m * np.sqrt(rng.uniform()), rng.uniform(0, 2 * np.pi)
    x, y, _ = scene.object_positions()[0]
    target = np.array([x + radius * np.cos(angle), y + radius * np.sin(angle),
                       scene.floor_z_m + TRIGGER_HEIGHT_M + scene.robot.grasp_point_above_tips_m])
    arm_rad = scene.kinematics.solve(target, scene.home_rad, scene.robot.position_joints)
    scene.arm.reset(arm_rad)


def grasp_success_rate(object_set: str, trials: int, offset_m: float, success_m: float,
                       seed: int, robot: str = "kuka") -> dict:
    """Run `trials` seeded grasps; returns the success rate and timing as a dict."""
    scene = ArmScene(SceneSpec(object_set=object_set), ROBOTS[robot]())
    task = GraspTask(success_height_m=success_m)
    rng = np.random.default_rng(seed)
    lifts, substeps, start = [], 0, time.perf_counter()
    for _ in range(trials):
        task.reset(scene, rng)
        place_over_object(scene, rng, offset_m)
        outcome = attempt_grasp(scene, True, task.lift_goal_m)
        lifts.append(float(outcome.lift_heights_m.max()))
        substeps += outcome.substeps
    elapsed = time.perf_counter() - start
    scene.close()
    lifts = np.array(lifts)
    return {"robot": robot, "object_set": object_set, "trials": trials, "offset_m": offset_m,
            "seed": seed, "success_rate": float(np.mean(lifts >= success_m)),
            "mean_lift_m": float(lifts.mean()), "ms_per_trial": 1000 * elapsed / trials,
            "substeps_per_grasp": substeps / trials}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robot", default="kuka", choices=sorted(ROBOTS), help="the arm")
    parser.add_argument("--object-set", default="cube", help="train, test or cube")
    parser.add_argument("--trials", type=int, default=100, help="grasps to attempt")
    parser.add_argument("--offset-m", type=float, default=0.02,
                        help="largest distance of the grasp point from the object's centre (m)")
    parser.add_argument("--success-m", type=float, default=0.1, help="lift that counts (m)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the trial sequence")
    parser.add_argument("--out", default=None,
                        help="JSON file for the figures with the command, machine, versions "
                             "and commit (printed only when absent)")
    args = parser.parse_args()
    result = grasp_success_rate(args.object_set, args.trials, args.offset_m, args.success_m,
                                args.seed, args.robot)
    print(json.dumps(result))
    if args.out:
        from marl_arm.atomic import write_json_atomic
        from marl_arm.provenance import provenance

        os.makedirs(os.path.dirname(args.out) or ".", exist_ok=True)
        write_json_atomic(args.out, {"command": "python " + " ".join(sys.argv), **result,
                                     **provenance()})


if __name__ == "__main__":
    main()
