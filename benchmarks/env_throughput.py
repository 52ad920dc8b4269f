"""Env throughput, exploring and grasping: steps per second, the time split, memory.

    python benchmarks/env_throughput.py                 # everything, writes results/speed/
    python benchmarks/env_throughput.py --seconds 5 --no-memory
    python benchmarks/env_throughput.py --robot kuka panda --no-reference --no-memory \
        --out results/speed/robots     # the arms side by side, with their speed ratio
    git worktree add /tmp/before <commit>
    python benchmarks/env_throughput.py --baseline-tree /tmp/before --no-reference --no-memory \
        --out results/speed/before-after   # this code against another commit's, with ratios

Throughput runs the ParallelEnv (3 joints, `object_set` train, one object, `max_cycles` 100)
in 1 and 2 processes (spawned, each its own env, started together; the figure is the sum of the
per-process rates) under two regimes: `random`, uniformly random per-joint actions (exploration,
where the automatic grasp is rare), and `scripted`, the scripted IK controller of `baselines/`
(a trained policy's episodes, nearly every one ending in a grasp after about 11 steps). The rate
counts the time inside the env's `step` and `reset` only: the controller's own IK is not the
env's cost. The split runs one process with timers around the physics of the actions, the
render, the automatic grasp (its physics apart), the reset (its settling physics apart) and the
policy; what is left of the env's time is Python overhead. With several `--robot`s, or a
`--baseline-tree` (a checkout of another commit, whose `marl_arm` and `baselines` the spawned
processes import instead), every measurement runs for each variant in turn, in the same
invocation, and the tables give the first variant's rate over each other's. The memory check
steps 20,000 times with a reset every 20 steps (1,000 resets) and reports the growth of resident
memory after the first 100 steps.

Beside ours, in the same session, pybullet's own KukaDiverseObjectEnv (the seed paper's env) is
timed by `reference_kukadiverse.py` in the venv that `make reference-venv` creates (it needs the
retired gym); without that venv the reference is skipped with a note.
"""
from __future__ import annotations

import argparse
import multiprocessing
import os
import subprocess
import sys
import time
from collections import defaultdict

import numpy as np

ENV_KWARGS = {"num_joints": 3, "object_set": "train", "num_objects": 1, "max_cycles": 100}
REGIMES = ("random", "scripted")
ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def _make_env(code_root: str, robot: str, obs_type: str, image_size: int):
    """An env built from the `marl_arm` under `code_root` (put first on this process's path)."""
    sys.path.insert(0, code_root)
    from marl_arm.envs.arm_grasp import ArmGraspEnv

    return ArmGraspEnv(robot=robot, obs_type=obs_type, image_size=image_size, **ENV_KWARGS)


def _policy(regime: str, seed: int):
    """`act(env) -> actions` of the regime: seeded random choices, or the scripted controller."""
    if regime == "scripted":
        from baselines import ScriptedIKPolicy

        controller = ScriptedIKPolicy()
        return controller.act
    rng = np.random.default_rng(seed)
    return lambda env: {a: int(rng.integers(env.config.actions_per_joint)) for a in env.agents}


def _worker(variant: dict, regime: str, obs_type: str, image_size: int, seconds: float,
            seed: int, ready, start, results):
    env = _make_env(variant["code_root"], variant["robot"], obs_type, image_size)
    act = _policy(regime, seed)
    env.reset(seed=seed)
    ready.put(os.getpid())
    start.wait()
    steps = episodes = 0
    env_seconds, began = 0.0, time.perf_counter()
    while time.perf_counter() - began < seconds:
        actions = act(env)
        tic = time.perf_counter()
        env.step(actions)
        steps += 1
        if not env.agents:
            episodes += 1
            env.reset()
        env_seconds += time.perf_counter() - tic
    results.put({"steps": steps, "episodes": episodes, "env_seconds": env_seconds})


def throughput(variant: dict, regime: str, obs_type: str, image_size: int, processes: int,
               seconds: float) -> dict:
    """Env steps per second of `processes` spawned envs running at once (sum of their rates)."""
    context = multiprocessing.get_context("spawn")
    ready, results, start = context.Queue(), context.Queue(), context.Event()
    workers = [context.Process(target=_worker, args=(variant, regime, obs_type, image_size,
                                                     seconds, 100 + k, ready, start, results))
               for k in range(processes)]
    for worker in workers:
        worker.start()
    for _ in workers:
        ready.get()
    start.set()
    rows = [results.get() for _ in workers]
    for worker in workers:
        worker.join()
    rate = sum(r["steps"] / r["env_seconds"] for r in rows)
    return {**_labels(variant), "regime": regime, "obs_type": obs_type, "image_size": image_size,
            "processes": processes, "steps_per_s": round(rate, 1),
            "steps": sum(r["steps"] for r in rows),
            "episodes": sum(r["episodes"] for r in rows), "seconds": seconds}


def _labels(variant: dict) -> dict:
    return {"robot": variant["robot"], "code": variant["code"]}


class _NestedTimers:
    """Wall time per category, exclusive: a call is charged to its own category less the calls
    timed inside it, which are charged to `"<outer> <inner>"` (e.g. `"grasp physics"`)."""

    def __init__(self):
        self.seconds = defaultdict(float)
        self._stack: list[list] = []

    def wrap(self, category: str, function):
        def timed(*args, **kwargs):
            name = f"{self._stack[-1][0]} {category}" if self._stack else category
            frame = [name, time.perf_counter(), 0.0]
            self._stack.append(frame)
            try:
                return function(*args, **kwargs)
            finally:
                self._stack.pop()
                total = time.perf_counter() - frame[1]
                self.seconds[name] += total - frame[2]
                if self._stack:
                    self._stack[-1][2] += total
        return timed


def _instrument(env, timers: _NestedTimers, grasps: list) -> None:
    """Put `timers` around the scene's physics, render and reset and the env's grasp; append each
    grasp's `GraspOutcome` to `grasps`."""
    import marl_arm.envs.arm_grasp as arm_grasp_module

    attempt = timers.wrap("grasp", arm_grasp_module.attempt_grasp)

    def recorded_attempt(*args, **kwargs):
        grasps.append(attempt(*args, **kwargs))
        return grasps[-1]

    arm_grasp_module.attempt_grasp = recorded_attempt
    scene = env.scene
    scene.step = timers.wrap("physics", scene.step)
    scene.render = timers.wrap("render", scene.render)
    scene.reset = timers.wrap("reset", scene.reset)
    scene.place_objects = timers.wrap("reset", scene.place_objects)


def _split_worker(variant: dict, regime: str, obs_type: str, image_size: int, seconds: float,
                  results) -> None:
    env = _make_env(variant["code_root"], variant["robot"], obs_type, image_size)
    timers, grasps = _NestedTimers(), []
    _instrument(env, timers, grasps)
    act = timers.wrap("policy", _policy(regime, 0))
    env.reset(seed=0)
    timers.seconds.clear()
    grasps.clear()
    steps = episodes = 0
    began = time.perf_counter()
    while time.perf_counter() - began < seconds:
        env.step(act(env))
        steps += 1
        if not env.agents:
            episodes += 1
            env.reset()
    total = time.perf_counter() - began - timers.seconds["policy"]
    results.put({"seconds": dict(timers.seconds), "steps": steps, "episodes": episodes,
                 "env_seconds": total, "grasps": len(grasps),
                 "grasp_substeps": sum(g.substeps for g in grasps),
                 "successes": sum(env.task.is_success(float(g.lift_heights_m.max()))
                                  for g in grasps)})


def cost_split(variant: dict, regime: str, obs_type: str, image_size: int, seconds: float
               ) -> dict:
    """Milliseconds per step in each part of the env, and per grasp (one spawned process).

    `ms_per_step` holds the env's parts (physics of the actions, render, grasp, grasp physics,
    reset, reset physics, python: the rest) and, outside the env's total, the policy's.
    """
    context = multiprocessing.get_context("spawn")
    results = context.Queue()
    worker = context.Process(target=_split_worker,
                             args=(variant, regime, obs_type, image_size, seconds, results))
    worker.start()
    row = results.get()
    worker.join()
    steps, grasps = row["steps"], max(row["grasps"], 1)
    split = {k: 1000 * v / steps for k, v in row["seconds"].items()}
    env_ms = 1000 * row["env_seconds"] / steps
    split["python"] = env_ms - sum(v for k, v in split.items() if k != "policy")
    grasp_s = row["seconds"].get("grasp", 0.0) + row["seconds"].get("grasp physics", 0.0)
    return {**_labels(variant), "regime": regime, "obs_type": obs_type, "image_size": image_size,
            "steps": steps, "episodes": row["episodes"], "grasps": row["grasps"],
            "grasp_successes": row["successes"],
            "ms_per_grasp": round(1000 * grasp_s / grasps, 2),
            "substeps_per_grasp": round(row["grasp_substeps"] / grasps, 1),
            "ms_per_step": {k: round(v, 3) for k, v in sorted(split.items())},
            "total_ms_per_step": round(env_ms, 3)}


def memory_growth(obs_type: str, image_size: int, steps: int = 20_000,
                  reset_every: int = 20) -> dict:
    """Resident memory growth (MB) over `steps` steps with a reset every `reset_every` steps."""
    import psutil

    from marl_arm.envs.arm_grasp import ArmGraspEnv

    env = ArmGraspEnv(obs_type=obs_type, image_size=image_size, **ENV_KWARGS)
    act = _policy("random", 0)
    process = psutil.Process()
    resets = 0
    baseline = None
    env.reset(seed=0)
    for step in range(1, steps + 1):
        if not env.agents or step % reset_every == 0:
            env.reset()
            resets += 1
        env.step(act(env))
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


def _variants(robots: list[str], baseline_tree: str | None) -> list[dict]:
    """What is measured in turn: each arm on this code, then each on the baseline tree's."""
    variants = [{"robot": r, "code": "this", "code_root": ROOT} for r in robots]
    if baseline_tree:
        root = os.path.abspath(baseline_tree)
        commit = subprocess.run(["git", "rev-parse", "HEAD"], cwd=root, capture_output=True,
                                text=True, check=True).stdout.strip()
        variants += [{"robot": r, "code": commit[:12], "code_root": root} for r in robots]
    return variants


def main() -> None:
    sys.path.insert(0, ROOT)
    from marl_arm.atomic import write_record
    from marl_arm.provenance import provenance
    from marl_arm.robots import ROBOTS

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=20.0, help="seconds per measurement")
    parser.add_argument("--image-size", type=int, default=64, help="pixel observation size")
    parser.add_argument("--robot", nargs="+", default=["kuka"], choices=sorted(ROBOTS),
                        help="the arm(s), measured in turn; the first is the ratios' numerator")
    parser.add_argument("--regime", nargs="+", default=list(REGIMES), choices=REGIMES,
                        help="random actions (exploration) and/or the scripted controller "
                             "(every episode ends in a grasp)")
    parser.add_argument("--obs-type", nargs="+", default=["pixels", "state"],
                        choices=["pixels", "state"], help="observation types to measure")
    parser.add_argument("--processes", nargs="+", type=int, default=[1, 2],
                        help="process counts of the throughput rows")
    parser.add_argument("--baseline-tree", default=None,
                        help="a checkout of another commit (`git worktree add`): every "
                             "measurement also runs on its code, and the ratios say this over it")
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
    reference = _reference(args)
    variants = _variants(args.robot, args.baseline_tree)
    grid = [(regime, obs) for regime in args.regime for obs in args.obs_type]
    rows = [throughput(v, regime, obs, args.image_size, procs, args.seconds)
            for regime, obs in grid for procs in args.processes for v in variants]
    for row in rows:
        print(row, flush=True)
    splits = [cost_split(v, regime, obs, args.image_size, args.seconds)
              for regime, obs in grid for v in variants]
    for split in splits:
        print(split, flush=True)
    memory = None if args.no_memory else memory_growth("pixels", args.image_size)
    print(memory)
    record = {"command": "python " + " ".join(sys.argv), "env_kwargs": ENV_KWARGS,
              "variants": [_labels(v) for v in variants], "note": args.note,
              "throughput": rows, "cost_split": splits, "memory": memory,
              "kuka_diverse_reference": reference, **provenance()}
    write_record(args.out, "env_throughput", record, _markdown(record))


def _reference(args) -> dict | None:
    """The KukaDiverseObjectEnv record, or None (with a note) when skipped."""
    if not args.no_reference and os.path.exists(args.reference_python):
        reference = kuka_diverse_reference(args.reference_python, args.seconds)
        print(reference, flush=True)
        return reference
    if not args.no_reference:
        print(f"KukaDiverseObjectEnv reference skipped: no {args.reference_python}; "
              "`make reference-venv` creates it", flush=True)
    return None


def _name(row: dict) -> str:
    return row["robot"] if row["code"] == "this" else f"{row['robot']} @ `{row['code']}`"


def _markdown(record: dict) -> str:
    names = list(dict.fromkeys(_name(v) for v in record["variants"]))
    rows = record["throughput"]
    counts = sorted({r["processes"] for r in rows})
    by = {(_name(r), r["regime"], r["obs_type"], r["processes"]): r["steps_per_s"] for r in rows}
    cells = list(dict.fromkeys((r["regime"], r["obs_type"]) for r in rows))
    lines = ["# Env throughput", "", f"`{record['command']}` on {record['machine']['cpu']} "
             f"({record['machine']['usable_cores']} cores), commit `{record['git_commit']}`, "
             f"{record['utc']}.", *([record["note"]] if record.get("note") else []), "",
             "Env steps per second (the time inside `step` and `reset`; the policy's excluded):",
             "", "| variant | regime | observation | "
             + " | ".join(f"{c} process{'es' if c > 1 else ''}" for c in counts) + " |",
             "|---" * (3 + len(counts)) + "|"]
    for regime, obs in cells:
        for name in names:
            rates = " | ".join(str(by[(name, regime, obs, c)]) for c in counts)
            lines.append(f"| {name} | {regime} | {obs} | {rates} |")
    lines += _ratio_lines(names, cells, counts, by)
    lines += _reference_lines(record, by, names[0])
    lines += _split_lines(record["cost_split"])
    if record["memory"]:
        m = record["memory"]
        lines += ["", f"Memory: {m['steps']} steps with {m['resets']} resets grew resident memory "
                      f"by {m['rss_growth_mb']} MB ({m['obs_type']})."]
    versions = ", ".join(f"{k} {v}" for k, v in record["versions"].items() if v)
    return "\n".join(lines + ["", f"Versions: {versions}.", ""])


def _ratio_lines(names: list[str], cells: list, counts: list[int], by: dict) -> list[str]:
    """One line per variant after the first: the first's steps/s over its, per measurement."""
    lines = []
    for other in names[1:]:
        ratios = ", ".join(f"{regime} {obs} {c} process{'es' if c > 1 else ''} "
                           f"{by[(names[0], regime, obs, c)] / by[(other, regime, obs, c)]:.2f}"
                           for regime, obs in cells for c in counts)
        lines += ["", f"Speed ratio {names[0]} / {other} (steps/s over steps/s, same "
                      f"invocation, measured in turn): {ratios}."]
    return lines


def _reference_lines(record: dict, by: dict, first: str) -> list[str]:
    reference = record.get("kuka_diverse_reference")
    if not reference or (first, "random", "pixels", 1) not in by:
        return []
    ours = by[(first, "random", "pixels", 1)]
    size = record["throughput"][0]["image_size"]
    line = (f"pybullet's KukaDiverseObjectEnv, same session, 48x48 pixels, one process: "
            f"{reference['steps_per_s']} steps/s; ours at {size}x{size} pixels under random "
            f"actions is {ours / reference['steps_per_s']:.1f}x faster.")
    if reference.get("versions"):
        line += " Its venv: " + ", ".join(
            f"{name} {version}" for name, version in reference["versions"].items()) + "."
    return ["", line]


def _split_lines(splits: list[dict]) -> list[str]:
    parts = sorted({k for split in splits for k in split["ms_per_step"]} - {"policy"})
    lines = ["", "Cost split, one process, ms per step (resets and grasps amortised; `grasp` is "
                 "its IK and Python, `grasp physics` its substeps; the policy is outside the "
                 "env's total):", "",
             "| variant | regime | observation | " + " | ".join(parts)
             + " | env total | policy | grasps (lifted) | ms per grasp | substeps per grasp |",
             "|---" * (len(parts) + 8) + "|"]
    for split in splits:
        cells = " | ".join(str(split["ms_per_step"].get(k, 0.0)) for k in parts)
        lines.append(f"| {_name(split)} | {split['regime']} | {split['obs_type']} | {cells} | "
                     f"{split['total_ms_per_step']} | {split['ms_per_step'].get('policy', 0.0)} "
                     f"| {split['grasps']} ({split['grasp_successes']}) | "
                     f"{split['ms_per_grasp']} | {split['substeps_per_grasp']} |")
    return lines


if __name__ == "__main__":
    main()
