"""Training throughput of every algorithm, and the policy forward time of the depth-study models.

    python benchmarks/train_throughput.py --frames 3000       # writes results/speed/

Throughput: each algorithm trains `--frames` frames (state with the MLP, pixels with the small
CNN; 1 and 2 collector workers) with the `TrainConfig` defaults, and the figure is the frames per
second of the whole loop (collection and learning) over its last batch row. Forward time: the
median of 20 forward passes at batch 1 of each model's Q-network on a 64x64 image (the paper's
Table 1 reports 0.82 s, 1.13 s and 1.35 s for its ResNets).
"""
from __future__ import annotations

import argparse
import os
import shutil
import sys
import tempfile
import time

import numpy as np
import torch

from marl_arm.atomic import write_record
from marl_arm.models import SingleNetwork, parameter_count, parameter_megabytes
from marl_arm.provenance import provenance
from marl_arm.trainers import ALGORITHMS, TrainConfig, Trainer
from marl_arm.trainers.metrics import read_metrics


def training_fps(algo: str, obs_type: str, workers: int, frames: int) -> float:
    """Frames per second of a short training run (collection and learning together)."""
    out = tempfile.mkdtemp(prefix=f"throughput-{algo}-")
    try:
        config = TrainConfig.from_options(
            algo=algo, obs_type=obs_type, model="mlp" if obs_type == "state" else "cnn",
            workers=workers, frames=frames, frames_per_batch=200 * workers, eval_every=frames,
            eval_episodes=1, out=out)
        Trainer(config).run()
        return [r for r in read_metrics(out) if r["kind"] == "train"][-1]["fps"]
    finally:
        shutil.rmtree(out, ignore_errors=True)


def forward_times(models=("cnn", "resnet18", "resnet34", "resnet50"), repeats: int = 20) -> list:
    """Median batch-1 forward time (ms), parameters and MB of each model's 27-action Q-network."""
    rows = []
    image = torch.randint(0, 256, (1, 64, 64, 3), dtype=torch.uint8)
    for name in models:
        network = SingleNetwork(name, (64, 64, 3), 27).eval()
        seconds = []
        with torch.no_grad():
            network(image)
            for _ in range(repeats):
                start = time.perf_counter()
                network(image)
                seconds.append(time.perf_counter() - start)
        rows.append({"model": name, "parameters": parameter_count(network),
                     "megabytes": round(parameter_megabytes(network), 1),
                     "forward_ms": round(1000 * float(np.median(seconds)), 2)})
        print(rows[-1], flush=True)
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=3000, help="frames per measurement")
    parser.add_argument("--out", default="results/speed", help="folder for the results")
    args = parser.parse_args()
    torch.set_num_threads(max(1, len(os.sched_getaffinity(0))))
    forwards = forward_times()
    rows = []
    for algo in ALGORITHMS:
        for obs_type in ("state", "pixels"):
            for workers in (1, 2):
                fps = training_fps(algo, obs_type, workers, args.frames)
                rows.append({"algo": algo, "obs_type": obs_type, "workers": workers,
                             "fps": round(fps, 1)})
                print(rows[-1], flush=True)
    record = {"command": "python " + " ".join(sys.argv), "frames": args.frames,
              "throughput": rows, "forward": forwards, "torch_threads": torch.get_num_threads(),
              **provenance()}
    write_record(args.out, "train_throughput", record, markdown(record))


def markdown(record: dict) -> str:
    by = {(r["algo"], r["obs_type"], r["workers"]): r["fps"] for r in record["throughput"]}
    lines = ["# Training throughput", "",
             f"`{record['command']}` on {record['machine']['cpu']} "
             f"({record['machine']['usable_cores']} cores), commit `{record['git_commit']}`, "
             f"{record['utc']}. Frames per second of the whole training loop.", "",
             "| algo | state, 1 worker | state, 2 workers | pixels (cnn), 1 worker | "
             "pixels (cnn), 2 workers |", "|---|---|---|---|---|"]
    for algo in ALGORITHMS:
        cells = [by[(algo, o, w)] for o in ("state", "pixels") for w in (1, 2)]
        lines.append(f"| {algo} | " + " | ".join(str(c) for c in cells) + " |")
    lines += ["", "Policy forward time at batch 1, 64x64 image, 27 Q-values:", "",
              "| model | parameters | MB | forward (ms) |", "|---|---|---|---|"]
    for r in record["forward"]:
        lines.append(f"| {r['model']} | {r['parameters']:,} | {r['megabytes']} | "
                     f"{r['forward_ms']} |")
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    main()
