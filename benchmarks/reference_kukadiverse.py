"""Steps per second of pybullet's own KukaDiverseObjectEnv, the seed paper's environment.

    make reference-venv     # once: .venv-reference, with pybullet and the retired gym it needs
    make reference          # this script in that venv -> results/speed/kukadiverse_reference.json
    .venv-reference/bin/python benchmarks/reference_kukadiverse.py --seconds 20 --image-size 48

The env ships inside the pybullet wheel (`pybullet_envs`), but it is written against the retired
`gym`: its package `__init__` reads `gym`'s `registry.env_specs` (deprecated in gym 0.24, gone
by 0.26; gym 0.23.1 has it without a warning), and it imports `pkg_resources`. With numpy 1.x
beside them, that is a venv of its own, never the project's. `benchmarks/env_throughput.py`
runs this script in that venv, when it exists, to put the figure beside its own in the same
session: the machines are shared, so compare the two as a ratio, not across sessions.

The measurement: discrete actions (7, with the env's "height hack": the gripper descends by
itself and grasps when low), drawn uniformly at random; one object from the training split;
`maxSteps` 20; resets included (each reloads the whole scene and lets the object settle for 500
substeps). The env draws from Python's and numpy's global generators, so `--seed` seeds both.
The last line printed is the JSON record: the rate, the settings, the package versions, the
machine and the commit.
"""
from __future__ import annotations

import argparse
import datetime
import importlib.util
import json
import os
import random
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
PACKAGES = ("pybullet", "gym", "numpy", "setuptools")
DISCRETE_ACTIONS = 7


def _provenance_module():
    """`marl_arm/provenance.py` (stdlib only), loaded by path: this venv has no marl_arm."""
    spec = importlib.util.spec_from_file_location(
        "marl_arm_provenance", os.path.join(ROOT, "marl_arm", "provenance.py"))
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def measure(seconds: float, image_size: int, num_objects: int, max_steps: int,
            seed: int) -> dict:
    """Steps, episodes and grasp successes of random discrete actions for `seconds` of wall time."""
    import numpy as np
    from pybullet_envs.bullet.kuka_diverse_object_gym_env import KukaDiverseObjectEnv

    random.seed(seed)
    np.random.seed(seed)
    env = KukaDiverseObjectEnv(renders=False, isDiscrete=True, removeHeightHack=False,
                               maxSteps=max_steps, width=image_size, height=image_size,
                               numObjects=num_objects)
    env.reset()
    steps = episodes = successes = 0
    began = time.perf_counter()
    while (elapsed := time.perf_counter() - began) < seconds:
        _, reward, done, _ = env.step(int(np.random.randint(DISCRETE_ACTIONS)))
        steps += 1
        if done:
            episodes += 1
            successes += int(reward > 0)
            env.reset()
    env.close()
    return {"steps": steps, "episodes": episodes, "seconds": round(elapsed, 3),
            "steps_per_s": round(steps / elapsed, 2),
            "success_rate": round(successes / episodes, 3) if episodes else None}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=20.0, help="wall time to measure")
    parser.add_argument("--image-size", type=int, default=48,
                        help="camera image width and height (the env's default is 48)")
    parser.add_argument("--num-objects", type=int, default=1, help="objects in the tray")
    parser.add_argument("--max-steps", type=int, default=20, help="actions per episode at most")
    parser.add_argument("--seed", type=int, default=0, help="seed of random and numpy.random")
    parser.add_argument("--out", default=None, help="also write the JSON record to this file")
    args = parser.parse_args()
    provenance = _provenance_module()
    record = {"env": "KukaDiverseObjectEnv", "command": "python " + " ".join(sys.argv),
              "settings": {"image_size": args.image_size, "num_objects": args.num_objects,
                           "max_steps": args.max_steps, "seed": args.seed,
                           "actions": "random, discrete (7), height hack", "objects": "train"},
              **measure(args.seconds, args.image_size, args.num_objects, args.max_steps,
                        args.seed),
              "versions": provenance.package_versions(PACKAGES),
              "machine": provenance.machine_info(),
              "git_commit": provenance.git_commit(),
              "utc": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds")}
    if args.out:
        os.makedirs(os.path.dirname(os.path.abspath(args.out)), exist_ok=True)
        with open(args.out + ".tmp", "w") as stream:
            json.dump(record, stream, indent=1)
            stream.write("\n")
        os.replace(args.out + ".tmp", args.out)
    print(json.dumps(record), flush=True)


if __name__ == "__main__":
    main()
