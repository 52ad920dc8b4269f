"""Env throughput: steps per second with random actions, resets included; the time split; memory.

    python benchmarks/env_throughput.py                 # everything, writes results/speed/
    python benchmarks/env_throughput.py --seconds 5 --no-memory
    python benchmarks/env_throughput.py --robot kuka panda --no-reference --no-memory \
        --out results/speed/robots     # the arms side by side, with their speed ratio

Throughput runs the ParallelEnv (3 joints, `object_set` train, one object, `max_cycles` 100)
with uniformly random per-joint actions in 1 and 2 processes (spawned, each its own env,
started together; the figure is the sum of the per-process rates). The split runs one process
with timers around the physics of the actions, the render, the automatic grasp and the reset;
what is left is Python overhead. With several `--robot`s every measurement runs for each arm in
turn, in the same invocation, and the table gives the first arm's rate over each other's. The
memory check steps 20,000 times with a reset every 20 steps
(1,000 resets) and reports the growth of resident memory after the first 100 steps.

Beside ours, in the same session, pybullet's own KukaDiverseObjectEnv (the seed paper's env) is
timed by `reference_kukadiverse.py` in the venv that `make reference-venv` creates (it needs the
retired gym); without that venv the reference is skipped with a note.
"""
from __future__ import annotations

import argparse
import multiprocessing
import os
import sys
import time
from collections import defaultdict

import numpy as np

ENV_KWARGS = {"num_joints": 3, "object_set": "train", "num_objects": 1, "max_cycles": 100}


def _random_actions(env, rng: np.random.Generator) -> dict:
    return {a: int(rng.integers(env.config.actions_per_joint)) for a in env.agents}


def _worker(robot: str, obs_type: str, image_size: int, seconds: float, seed: int, ready, start,
            results):
    from marl_arm.envs.arm_grasp import ArmGraspEnv

    env = ArmGraspEnv(robot=robot, obs_type=obs_type, image_size=image_size, **ENV_KWARGS)
    rng = np.random.default_rng(seed)
    env.reset(seed=seed)
    ready.put(os.getpid())
    start.wait()
    steps = episodes = 0
    began = time.perf_counter()
    while (elapsed := time.perf_counter() - began) < seconds:
        env.step(_random_actions(env, rng))
        steps += 1
        if not env.agents:
            episodes += 1
            env.reset()
    results.put({"steps": steps, "episodes": episodes, "seconds": elapsed})


def throughput(obs_type: str, image_size: int, processes: int, seconds: float,
               robot: str = "kuka") -> dict:
    """Steps per second of `processes` spawned envs running at once (sum of their rates)."""
    context = multiprocessing.get_context("spawn")
    ready, results, start = context.Queue(), context.Queue(), context.Event()
    workers = [context.Process(target=_worker, args=(robot, obs_type, image_size, seconds,
                                                     100 + k, ready, start, results))
               for k in range(processes)]
    for worker in workers:
        worker.start()
    for _ in workers:
        ready.get()
    start.set()
    rows = [results.get() for _ in workers]
    for worker in workers:
        worker.join()
    rate = sum(r["steps"] / r["seconds"] for r in rows)
    return {"robot": robot, "obs_type": obs_type, "image_size": image_size, "processes": processes,
            "steps_per_s": round(rate, 1), "steps": sum(r["steps"] for r in rows),
            "episodes": sum(r["episodes"] for r in rows), "seconds": seconds}


class _ExclusiveTimers:
    """Wall time per category, each call charged to the innermost timed category only."""

    def __init__(self):
        self.seconds = defaultdict(float)
        self._stack: list[list] = []

    def wrap(self, category: str, function):
        def timed(*args, **kwargs):
            frame = [category, time.perf_counter(), 0.0]
            self._stack.append(frame)
            try:
                return function(*args, **kwargs)
            finally:
                self._stack.pop()
                total = time.perf_counter() - frame[1]
                self.seconds[category] += total - frame[2]
                if self._stack:
                    self._stack[-1][2] += total
        return timed


def cost_split(obs_type: str, image_size: int, seconds: float, robot: str = "kuka") -> dict:
    """Milliseconds per step spent in physics, render, grasp, reset and Python (one process)."""
    import marl_arm.envs.arm_grasp as arm_grasp_module
    from marl_arm.envs.arm_grasp import ArmGraspEnv

    timers = _ExclusiveTimers()
    original_grasp = arm_grasp_module.attempt_grasp
    arm_grasp_module.attempt_grasp = timers.wrap("grasp", original_grasp)
    try:
        env = ArmGraspEnv(robot=robot, obs_type=obs_type, image_size=image_size, **ENV_KWARGS)
        scene = env.scene
        scene.step = timers.wrap("physics", scene.step)
        scene.render = timers.wrap("render", scene.render)
        scene.reset = timers.wrap("reset", scene.reset)
        scene.place_objects = timers.wrap("reset", scene.place_objects)
        rng = np.random.default_rng(0)
        env.reset(seed=0)
        timers.seconds.clear()
        steps, began = 0, time.perf_counter()
        while time.perf_counter() - began < seconds:
            env.step(_random_actions(env, rng))
            steps += 1
            if not env.agents:
                env.reset()
        total = time.perf_counter() - began
    finally:
        arm_grasp_module.attempt_grasp = original_grasp
    split = {k: 1000 * v / steps for k, v in timers.seconds.items()}
    split["python"] = 1000 * total / steps - sum(split.values())
    return {"robot": robot, "obs_type": obs_type, "image_size": image_size, "steps": steps,
            "ms_per_step": {k: round(v, 3) for k, v in sorted(split.items())},
            "total_ms_per_step": round(1000 * total / steps, 3)}


def memory_growth(obs_type: str, image_size: int, steps: int = 20_000,
                  reset_every: int = 20) -> dict:
    """Resident memory growth (MB) over `steps` steps with a reset every `reset_every` steps."""
    import psutil

    from marl_arm.envs.arm_grasp import ArmGraspEnv

    env = ArmGraspEnv(obs_type=obs_type, image_size=image_size, **ENV_KWARGS)
    rng = np.random.default_rng(0)
    process = psutil.Process()
    resets = 0
    baseline = None
    env.reset(seed=0)
    for step in range(1, steps + 1):
        if not env.agents or step % reset_every == 0:
            env.reset()
            resets += 1
        env.step(_random_actions(env, rng))
        if step == 100:
            baseline = process.memory_info().rss
    growth = (process.memory_info().rss - baseline) / 2**20
    return {"obs_type": obs_type, "steps": steps, "resets": resets,
            "rss_growth_mb": round(growth, 1)}


REFERENCE_SCRIPT = os.path.join(os.path.dirname(os.path.abspath(__file__)),
                                "reference_kukadiverse.py")
REFERENCE_PYTHON = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))),
                                ".venv-reference", "bin", "python")


def kuka_diverse_reference(python: str, seconds: float) -> dict:
    """pybullet's KukaDiverseObjectEnv (48x48, one object) timed by `reference_kukadiverse.py`.

    `python` is that of the venv `make reference-venv` creates (the env needs the retired gym);
    returns the script's JSON record (rate, settings, that venv's package versions) less the
    machine, which is this one.
    """
    import json
    import subprocess

    command = [python, REFERENCE_SCRIPT, "--seconds", str(seconds), "--image-size", "48"]
    output = subprocess.run(command, capture_output=True, text=True, check=True).stdout
    record = json.loads(next(line for line in reversed(output.splitlines())
                             if line.startswith("{")))
    return {key: record[key] for key in ("env", "settings", "steps", "episodes", "steps_per_s",
                                         "success_rate", "versions", "command")}


def main() -> None:
    sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    from marl_arm.atomic import write_json_atomic, write_text_atomic
    from marl_arm.provenance import provenance
    from marl_arm.robots import ROBOTS

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=20.0, help="seconds per measurement")
    parser.add_argument("--image-size", type=int, default=64, help="pixel observation size")
    parser.add_argument("--robot", nargs="+", default=["kuka"], choices=sorted(ROBOTS),
                        help="the arm(s), measured in turn; the first is the ratios' numerator")
    parser.add_argument("--no-memory", action="store_true", help="skip the memory check")
    parser.add_argument("--note", default="", help="what else ran on the machine meanwhile "
                                                   "(written beside the figures)")
    parser.add_argument("--out", default="results/speed", help="folder for the results")
    parser.add_argument("--reference-python", default=REFERENCE_PYTHON,
                        help="python of the venv `make reference-venv` creates, to time "
                             "pybullet's own KukaDiverseObjectEnv beside ours (skipped, "
                             "with a note, where it does not exist)")
    parser.add_argument("--no-reference", action="store_true",
                        help="skip the KukaDiverseObjectEnv reference")
    args = parser.parse_args()
    reference = None
    if not args.no_reference and os.path.exists(args.reference_python):
        reference = kuka_diverse_reference(args.reference_python, args.seconds)
        print(reference, flush=True)
    elif not args.no_reference:
        print(f"KukaDiverseObjectEnv reference skipped: no {args.reference_python}; "
              "`make reference-venv` creates it", flush=True)
    rows = [throughput(obs, args.image_size, procs, args.seconds, robot)
            for obs in ("pixels", "state") for procs in (1, 2) for robot in args.robot]
    for row in rows:
        print(row, flush=True)
    splits = [cost_split(obs, args.image_size, args.seconds, robot)
              for obs in ("pixels", "state") for robot in args.robot]
    for split in splits:
        print(split, flush=True)
    memory = None if args.no_memory else memory_growth("pixels", args.image_size)
    print(memory)
    record = {"command": "python " + " ".join(sys.argv), "env_kwargs": ENV_KWARGS,
              "robots": args.robot, "note": args.note,
              "throughput": rows, "cost_split": splits, "memory": memory,
              "kuka_diverse_reference": reference, **provenance()}
    write_json_atomic(os.path.join(args.out, "env_throughput.json"), record)
    write_text_atomic(os.path.join(args.out, "env_throughput.md"), _markdown(record))


def _markdown(record: dict) -> str:
    robots = record["robots"]
    by = {(r["robot"], r["obs_type"], r["processes"]): r["steps_per_s"]
          for r in record["throughput"]}
    lines = ["# Env throughput", "", f"`{record['command']}` on {record['machine']['cpu']} "
             f"({record['machine']['usable_cores']} cores), commit `{record['git_commit']}`, "
             f"{record['utc']}.", *([record["note"]] if record.get("note") else []), "",
             "| robot | observation | 1 process (steps/s) | 2 processes (steps/s) | scaling |",
             "|---|---|---|---|---|"]
    for obs in ("pixels", "state"):
        for robot in robots:
            one, two = by[(robot, obs, 1)], by[(robot, obs, 2)]
            lines.append(f"| {robot} | {obs} | {one} | {two} | {two / one:.2f}x |")
    lines += _ratio_lines(robots, by)
    reference = record.get("kuka_diverse_reference")
    if reference:
        ours = by[(robots[0], "pixels", 1)]
        size = record["throughput"][0]["image_size"]
        lines += ["", f"pybullet's KukaDiverseObjectEnv, same session, 48x48 pixels, one process: "
                      f"{reference['steps_per_s']} steps/s; ours at {size}x{size} pixels is "
                      f"{ours / reference['steps_per_s']:.1f}x faster."]
        if reference.get("versions"):
            lines[-1] += " Its venv: " + ", ".join(
                f"{name} {version}" for name, version in reference["versions"].items()) + "."
    parts = sorted({k for split in record["cost_split"] for k in split["ms_per_step"]})
    lines += ["", "Cost split, one process, ms per step (resets and grasps amortised):", "",
              "| robot | observation | " + " | ".join(parts) + " | total |",
              "|---" * (len(parts) + 3) + "|"]
    for split in record["cost_split"]:
        cells = " | ".join(str(split["ms_per_step"].get(k, 0.0)) for k in parts)
        lines.append(f"| {split['robot']} | {split['obs_type']} | {cells} | "
                     f"{split['total_ms_per_step']} |")
    if record["memory"]:
        m = record["memory"]
        lines += ["", f"Memory: {m['steps']} steps with {m['resets']} resets grew resident memory "
                      f"by {m['rss_growth_mb']} MB ({m['obs_type']})."]
    versions = ", ".join(f"{k} {v}" for k, v in record["versions"].items() if v)
    return "\n".join(lines + ["", f"Versions: {versions}.", ""])


def _ratio_lines(robots: list[str], by: dict) -> list[str]:
    """One line per arm after the first: the first arm's steps/s over its, per measurement."""
    lines = []
    for other in robots[1:]:
        ratios = ", ".join(f"{obs} {procs} process{'es' if procs > 1 else ''} "
                           f"{by[(robots[0], obs, procs)] / by[(other, obs, procs)]:.2f}"
                           for obs in ("pixels", "state") for procs in (1, 2))
        lines += ["", f"Speed ratio {robots[0]}/{other} (steps/s over steps/s, same "
                      f"invocation, measured in turn): {ratios}."]
    return lines


if __name__ == "__main__":
    main()
