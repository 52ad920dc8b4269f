"""Run metrics: one JSON line per row in `metrics.jsonl`, mirrored to TensorBoard.

Rows carry `kind` ("train" or "eval"), `frames` and `wall_s`; names are grouped by prefix
(`train/`, `eval/`, `perf/`) as TensorBoard tags.
"""
from __future__ import annotations

import json
import os

from torch.utils.tensorboard import SummaryWriter

from marl_arm.atomic import write_text_atomic

METRICS_NAME = "metrics.jsonl"


class MetricsLog:
    """Appends rows to `run_dir/metrics.jsonl` and writes scalars to `run_dir/tensorboard/`."""

    def __init__(self, run_dir: str):
        os.makedirs(run_dir, exist_ok=True)
        self.path = os.path.join(run_dir, METRICS_NAME)
        self._writer = SummaryWriter(os.path.join(run_dir, "tensorboard"))

    def write(self, kind: str, frames: int, wall_s: float, values: dict) -> dict:
        row = {"kind": kind, "frames": int(frames), "wall_s": round(float(wall_s), 3), **values}
        with open(self.path, "a") as stream:
            stream.write(json.dumps(row) + "\n")
            stream.flush()
            os.fsync(stream.fileno())
        for name, value in values.items():
            if isinstance(value, (int, float)) and not isinstance(value, bool):
                self._writer.add_scalar(f"{kind}/{name}", value, frames)
        self._writer.flush()
        return row

    def truncate_after(self, frames: int) -> None:
        """Drop rows past `frames` (written after the checkpoint a resumed run starts from),
        and a last row a kill or a full disk left half written (it is past the checkpoint
        too: rows are written after the state they report)."""
        if not os.path.exists(self.path):
            return
        with open(self.path) as stream:
            lines = stream.readlines()
        if lines and not lines[-1].endswith("\n"):
            lines.pop()
        kept = []
        for number, line in enumerate(lines, 1):
            try:
                row = json.loads(line)
            except json.JSONDecodeError as error:
                raise ValueError(f"{self.path}: line {number} is not a metrics row "
                                 f"({error})") from None
            if row["frames"] <= frames:
                kept.append(line)
        write_text_atomic(self.path, "".join(kept))

    def close(self) -> None:
        self._writer.close()


def read_metrics(run_dir: str) -> list[dict]:
    """All rows of a run's `metrics.jsonl`."""
    with open(os.path.join(run_dir, METRICS_NAME)) as stream:
        return [json.loads(line) for line in stream]
