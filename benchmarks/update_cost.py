"""What one Q-learning update of an image encoder costs, per model and precision, and how
close it runs to what this core can compute.

    python benchmarks/update_cost.py --models cnn resnet18 --precisions float32 bfloat16

One update as dqn's does it on pixels: two no-grad forwards (the double-Q target's online and
target passes), one forward and backward, an Adam step; `--batch` (128) uint8 images of
`--image-size` (64) pixels a side, the real encoder (`marl_arm.models.make_encoder`) under a
linear head of 27 Q-values, on `--device` (cpu, with torch at one thread, or a GPU: `cuda`,
whose time per update prices the `paper` profile there). Every model and precision is timed in turn,
`--reps` rounds interleaved, so that load drift on a shared machine falls on all alike; the
table gives the median and each row's time over the float32 row of its model.

Its arithmetic: the floating-point operations of one update (torch's `FlopCounterMode`:
convolutions and matrix products, forward and backward, a multiply-add counted as two), over
its median time, against the rate of a float32 matrix product of `MATMUL_SIZE` squared at one
thread, timed in the same rounds (what this core sustains on dense work). An update near that
rate is bound by arithmetic: only fewer operations make it faster.
"""
from __future__ import annotations

import argparse
import os
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)


MATMUL_SIZE = 1024
MATMUL = ("matmul", "float32")  # the reference's key among the timed functions


def make_update(model: str, precision: str, batch: int, size: int, device: str):
    """A function running one update of `model` at `precision` on a fixed random batch of
    `batch` images of `size` x `size` pixels, on `device`."""
    import torch
    from torch import nn

    from marl_arm.models import make_encoder

    torch.manual_seed(0)
    encoder = make_encoder(model, (size, size, 3), precision=precision)
    network = nn.Sequential(encoder, nn.Linear(encoder.features, 27)).to(device)
    optimizer = torch.optim.Adam(network.parameters(), 3e-4)
    images = torch.randint(0, 256, (batch, size, size, 3), dtype=torch.uint8).to(device)

    def update() -> None:
        with torch.no_grad():
            target = network(images)
            network(images)  # the online network's pick of the next action (double Q)
        loss = (network(images) - target).pow(2).mean()
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
    return update


def make_matmul(device: str):
    """A float32 matrix product of `MATMUL_SIZE` squared on `device`, and its operation
    count."""
    import torch

    torch.manual_seed(0)
    a, b = (torch.randn(MATMUL_SIZE, MATMUL_SIZE, device=device) for _ in range(2))
    return lambda: torch.mm(a, b), 2 * MATMUL_SIZE ** 3


def operations(function) -> int:
    """Floating-point operations of one call of `function` (see the module docstring)."""
    from torch.utils.flop_counter import FlopCounterMode

    with FlopCounterMode(display=False) as counter:
        function()
    return counter.get_total_flops()


def measure(models: list[str], precisions: list[str], batch: int, size: int, reps: int,
            device: str = "cpu") -> tuple[list[dict], dict]:
    """(rows, reference): the median seconds and operations per update of every (model,
    precision), and of the reference matrix product, timed in `reps` interleaved rounds after
    one warm-up call each."""
    import torch

    torch.set_num_threads(1)
    functions = {(m, p): make_update(m, p, batch, size, device)
                 for m in models for p in precisions}
    functions[MATMUL], matmul_operations = make_matmul(device)
    synchronize = torch.cuda.synchronize if device.startswith("cuda") else (lambda: None)
    counts = {key: operations(function) for key, function in functions.items()}
    counts[MATMUL] = matmul_operations
    times: dict = {key: [] for key in functions}
    for _ in range(reps):
        for key, function in functions.items():
            synchronize()
            start = time.perf_counter()
            function()
            synchronize()
            times[key].append(time.perf_counter() - start)
    rows = [{"model": m, "precision": p, "median_s": sorted(times[(m, p)])[reps // 2],
             "seconds": times[(m, p)], "operations": counts[(m, p)]}
            for (m, p) in functions if (m, p) != MATMUL]
    median = sorted(times[MATMUL])[reps // 2]
    return rows, {"size": MATMUL_SIZE, "median_s": median, "seconds": times[MATMUL],
                  "gflop_per_s": counts[MATMUL] / median / 1e9}


def markdown(record: dict) -> str:
    reference = {row["model"]: row["median_s"] for row in record["rows"]
                 if row["precision"] == "float32"}
    size, matmul = record["image_size"], record["matmul"]
    lines = ["# One Q-learning update of an image encoder", "",
             f"`{record['command']}` on {record['machine']['cpu']} "
             f"({record['machine']['usable_cores']} cores, "
             f"{record['machine'].get('cpu_capability') or '?'}, bfloat16 in hardware: "
             f"{'yes' if record['machine'].get('bfloat16_native') else 'no'}), "
             f"commit `{record['git_commit']}`, "
             f"{record['utc']}, torch {record['versions']['torch']}, "
             f"{record.get('device_name', 'one CPU thread')}. "
             f"{record['note']}".rstrip(), "",
             f"Batch {record['batch']} of {size}x{size} images, {record['reps']} interleaved "
             "rounds: two no-grad forwards, a forward and backward, an Adam step. A float32 "
             f"matrix product of {matmul['size']} squared ran at {matmul['gflop_per_s']:.1f} "
             "GFLOP/s in the same rounds, the column `of matmul's rate` compares with it.", "",
             "| model | precision | median s per update | GFLOP per update | GFLOP/s | "
             "of matmul's rate | vs float32 |", "|---|---|---|---|---|---|---|"]
    for row in record["rows"]:
        ratio = reference.get(row["model"]) if row["precision"] != "float32" else None
        rate = row["operations"] / row["median_s"] / 1e9
        lines.append(f"| {row['model']} | {row['precision']} | {row['median_s']:.3f} | "
                     f"{row['operations'] / 1e9:.1f} | {rate:.1f} | "
                     f"{rate / matmul['gflop_per_s']:.0%} | "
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
    parser.add_argument("--image-size", type=int, default=64, help="pixels a side")
    parser.add_argument("--device", default="cpu", help="cpu (one thread) or a GPU (cuda)")
    parser.add_argument("--reps", type=int, default=3)
    parser.add_argument("--note", default="", help="what else ran on the machine")
    parser.add_argument("--out", default="results/speed", help="folder for the results")
    args = parser.parse_args()
    import torch

    from marl_arm.atomic import write_record
    from marl_arm.provenance import provenance

    rows, matmul = measure(args.models, args.precisions, args.batch, args.image_size,
                           args.reps, args.device)
    device_name = ("one CPU thread" if args.device == "cpu"
                   else f"{args.device}: {torch.cuda.get_device_name(args.device)}")
    record = {"command": "python " + " ".join(sys.argv), "batch": args.batch,
              "image_size": args.image_size, "reps": args.reps, "note": args.note,
              "device": args.device, "device_name": device_name, "rows": rows,
              "matmul": matmul, **provenance()}
    write_record(args.out, "update_cost", record, markdown(record))
    print(markdown(record))


if __name__ == "__main__":
    main()
