"""How much of Stable-Baselines3's training wall clock is spent inside our env.

    pip install -e .[sb3]
    python benchmarks/sb3_env_share.py --seeds 0 1 2

SB3's DQN and PPO at the side-by-side's settings (`benchmarks/sb3_side_by_side.py`, `build_sb3`)
train `--frames` (15,000) on `marl_arm/ArmGraspSingle-v0` / `ArmGraspVector-v0`, one process,
one torch thread, while the unwrapped env's `step` and `reset` are timed. The share bounds any
learner on the same env and episodes in one process: its wall clock is at least its own time in
the env, so where SB3 spends a share s of its wall clock in the env, no learner whose episodes
cost as much can take less than s of SB3's wall clock (the throughput issue asks for 0.5).
Each run is in a fresh process, the runs in turn; the load average at each start is recorded.
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)
sys.path.insert(0, os.path.join(ROOT, "benchmarks"))


def measure(algo: str, seed: int, frames: int) -> dict:
    """Train SB3's `algo` for `frames` in this process; its wall clock and time in the env."""
    import torch
    from sb3_side_by_side import build_sb3, require_sb3

    require_sb3()
    torch.set_num_threads(1)
    model, venv = build_sb3(algo, seed)
    env = venv.venv.envs[0].unwrapped
    spent = {"step_s": 0.0, "reset_s": 0.0, "steps": 0}

    def timed(method, key):
        def call(*args, **kwargs):
            start = time.perf_counter()
            try:
                return method(*args, **kwargs)
            finally:
                spent[key] += time.perf_counter() - start
        return call

    step = timed(env.step, "step_s")

    def counted_step(action):
        spent["steps"] += 1
        return step(action)

    env.step, env.reset = counted_step, timed(env.reset, "reset_s")
    load = os.getloadavg()
    start = time.perf_counter()
    model.learn(total_timesteps=frames)
    train_s = time.perf_counter() - start
    venv.close()
    env_s = spent["step_s"] + spent["reset_s"]
    return {"algo": algo, "seed": seed, "frames": spent["steps"], "train_s": train_s,
            **spent, "env_s": env_s, "env_share": env_s / train_s,
            "loadavg_start": [round(x, 2) for x in load]}


def markdown(record: dict) -> str:
    """The record as a table, one row per run, and the bound it sets."""
    lines = ["# Stable-Baselines3: its time inside our env", "",
             f"`{record['command']}` on {record['machine']['cpu']} "
             f"({record['machine']['logical_cores']} cores), commit `{record['git_commit']}`, "
             f"{record['utc']}, stable-baselines3 {record['sb3_version']}, torch "
             f"{record['versions'].get('torch')}. {record['note']}", "",
             "SB3's training wall clock (`model.learn`, one process, one torch thread) and the "
             "time inside the unwrapped env's `step` and `reset`; the settings are "
             "`benchmarks/sb3_side_by_side.py`'s.", "",
             "| algo | seed | frames | training s | env s (step + reset) | env share | env ms a "
             "frame | rest ms a frame | load average at start |",
             "|---|---|---|---|---|---|---|---|---|"]
    for row in record["rows"]:
        per_frame = 1000 / row["frames"]
        lines.append(f"| {row['algo']} | {row['seed']} | {row['frames']} | "
                     f"{row['train_s']:.1f} | {row['env_s']:.1f} | {row['env_share']:.0%} | "
                     f"{row['env_s'] * per_frame:.2f} | "
                     f"{(row['train_s'] - row['env_s']) * per_frame:.2f} | "
                     f"{row['loadavg_start'][0]} |")
    lines += ["", "A learner on the same env and episodes spends at least its env time, so its "
              "wall clock is at least the env share of SB3's: the lowest share per algorithm, "
              + ", ".join(f"{algo} {share:.0%}" for algo, share in record["bounds"].items())
              + "."]
    return "\n".join(lines) + "\n"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--algos", nargs="+", default=["dqn", "ppo"], choices=["dqn", "ppo"])
    parser.add_argument("--seeds", nargs="+", type=int, default=[0])
    parser.add_argument("--frames", type=int, default=15_000)
    parser.add_argument("--note", default="", help="what else ran on the machine")
    parser.add_argument("--out", default="results/speed/sb3_env_share",
                        help="folder for the results")
    parser.add_argument("--one", nargs=2, metavar=("ALGO", "SEED"), help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.one:  # a run in its own process: print its row
        print(json.dumps(measure(args.one[0], int(args.one[1]), args.frames)))
        return
    from sb3_side_by_side import require_sb3

    from marl_arm.atomic import write_record
    from marl_arm.provenance import provenance

    require_sb3()
    import stable_baselines3

    origin = provenance()  # the code that runs: read before the runs, not after them
    rows = []
    for seed in args.seeds:
        for algo in args.algos:
            done = subprocess.run([sys.executable, __file__, "--one", algo, str(seed),
                                   "--frames", str(args.frames)], capture_output=True,
                                  text=True)
            if done.returncode:
                sys.exit(f"error: the run of {algo} seed {seed} failed:\n{done.stderr}")
            rows.append(json.loads(done.stdout.strip().splitlines()[-1]))
            print(f"{algo} seed {seed}: {rows[-1]['env_share']:.0%} of "
                  f"{rows[-1]['train_s']:.1f} s in the env", flush=True)
    bounds = {algo: min(r["env_share"] for r in rows if r["algo"] == algo) for algo in args.algos}
    record = {"command": "python " + " ".join(sys.argv), "frames": args.frames,
              "note": args.note, "rows": rows, "bounds": bounds,
              "sb3_version": stable_baselines3.__version__, **origin}
    write_record(args.out, "sb3_env_share", record, markdown(record))
    print(markdown(record))


if __name__ == "__main__":
    main()
