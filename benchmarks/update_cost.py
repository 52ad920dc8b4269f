"""What one Q-learning update of an image encoder costs, per model and precision.

    python benchmarks/update_cost.py --models cnn resnet18 --precisions float32 bfloat16

One update as dqn's does it on pixels: two no-grad forwards (the double-Q target's online and
target passes), one forward and backward, an Adam step; `--batch` (128) uint8 64x64 images, the
real encoder (`marl_arm.models.make_encoder`) under a linear head of 27 Q-values, torch at one
thread. Every model and precision is timed in turn, `--reps` rounds interleaved, so that load
drift on a shared machine falls on all alike; the table gives the median and each row's time
over the float32 row of its model.
"""
from __future__ import annotations

import argparse
import os
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)


def make_update(model: str, precision: str, batch: int):
    """A function running one update of `model` at `precision` on a fixed random batch."""
    import torch
    from torch import nn

    from marl_arm.models import make_encoder

    torch.manual_seed(0)
    encoder = make_encoder(model, (64, 64, 3), precision=precision)
    network = nn.Sequential(encoder, nn.Linear(encoder.features, 27))
    optimizer = torch.optim.Adam(network.parameters(), 3e-4)
    images = torch.randint(0, 256, (batch, 64, 64, 3), dtype=torch.uint8)

    def update() -> None:
        with torch.no_grad():
            target = network(images)
            network(images)  # the online network's pick of the next action (double Q)
        loss = (network(images) - target).pow(2).mean()
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
    return update


def measure(models: list[str], precisions: list[str], batch: int, reps: int) -> list[dict]:
    """Median seconds per update of every (model, precision), `reps` interleaved rounds after
    one warm-up update each."""
    import torch

    torch.set_num_threads(1)
    updates = {(m, p): make_update(m, p, batch) for m in models for p in precisions}
    for update in updates.values():
        update()
    times: dict = {key: [] for key in updates}
    for _ in range(reps):
        for key, update in updates.items():
            start = time.perf_counter()
            update()
            times[key].append(time.perf_counter() - start)
    return [{"model": m, "precision": p, "median_s": sorted(times[(m, p)])[reps // 2],
             "seconds": times[(m, p)]} for (m, p) in updates]


def markdown(record: dict) -> str:
    reference = {row["model"]: row["median_s"] for row in record["rows"]
                 if row["precision"] == "float32"}
    lines = ["# One Q-learning update of an image encoder", "",
             f"`{record['command']}` on {record['machine']['cpu']} "
             f"({record['machine']['usable_cores']} cores, "
             f"{record['machine'].get('cpu_capability') or '?'}, bfloat16 in hardware: "
             f"{'yes' if record['machine'].get('bfloat16_native') else 'no'}), "
             f"commit `{record['git_commit']}`, "
             f"{record['utc']}, torch {record['versions']['torch']}, one thread. "
             f"{record['note']}".rstrip(), "",
             f"Batch {record['batch']} of 64x64 images, {record['reps']} interleaved rounds: two "
             "no-grad forwards, a forward and backward, an Adam step.", "",
             "| model | precision | median s per update | vs float32 |", "|---|---|---|---|"]
    for row in record["rows"]:
        ratio = reference.get(row["model"]) if row["precision"] != "float32" else None
        lines.append(f"| {row['model']} | {row['precision']} | {row['median_s']:.3f} | "
                     + (_speed_ratio(ratio, row["median_s"]) if ratio else "– |"))
    return "\n".join(lines) + "\n"


def _speed_ratio(reference_s: float, seconds: float) -> str:
    ratio = reference_s / seconds
    return f"{ratio:.2f}x faster |" if ratio >= 1 else f"{1 / ratio:.2f}x slower |"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--models", nargs="+", default=["cnn", "resnet18"])
    parser.add_argument("--precisions", nargs="+", default=["float32", "bfloat16"])
    parser.add_argument("--batch", type=int, default=128)
    parser.add_argument("--reps", type=int, default=3)
    parser.add_argument("--note", default="", help="what else ran on the machine")
    parser.add_argument("--out", default="results/speed", help="folder for the results")
    args = parser.parse_args()
    from marl_arm.atomic import write_json_atomic, write_text_atomic
    from marl_arm.provenance import provenance

    record = {"command": "python " + " ".join(sys.argv), "batch": args.batch, "reps": args.reps,
              "note": args.note, "rows": measure(args.models, args.precisions, args.batch,
                                                 args.reps), **provenance()}
    write_json_atomic(os.path.join(args.out, "update_cost.json"), record)
    write_text_atomic(os.path.join(args.out, "update_cost.md"), markdown(record))
    print(markdown(record))


if __name__ == "__main__":
    main()
