"""The study plots: learning curves (mean over seeds with a 95% bootstrap band) and the table chart.

Every figure is drawn from `runs.jsonl` rows (through `tables.group_rows`) and written atomically;
each has the signature `draw(groups, table, title, path) -> path` that a study's `plots` name.
"""
from __future__ import annotations

import os

import numpy as np

from marl_arm.bench.stats import mean_band
from marl_arm.bench.tables import CONVERGED_SUCCESS, RowGroup, Table


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(figure, path: str) -> str:
    os.makedirs(os.path.dirname(path), exist_ok=True)
    temp = path + ".tmp.png"
    figure.savefig(temp, dpi=110)
    os.replace(temp, path)
    return path


def _aligned_curves(group: RowGroup) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """(frames, wall_s, success) of shape (points,), (seeds, points), (seeds, points): the
    evaluation points every seed reached."""
    curves = [c for c in group.curves.values() if c]
    if not curves:
        return None
    points = min(len(c) for c in curves)
    frames = np.array([r["frames"] for r in curves[0][:points]], dtype=float)
    wall = np.array([[r["wall_s"] for r in c[:points]] for c in curves], dtype=float)
    success = np.array([[r["success_rate"] for r in c[:points]] for c in curves], dtype=float)
    return frames, wall, success


def learning_curves(groups: list[RowGroup], table: Table, title: str, path: str) -> str:
    """Success rate against frames and against wall clock, one line per learned row."""
    plt = _pyplot()
    figure, (by_frames, by_time) = plt.subplots(1, 2, figsize=(11, 4.2), sharey=True)
    colours = plt.get_cmap("tab10")
    for k, group in enumerate(g for g in groups if g.kind == "learned"):
        aligned = _aligned_curves(group)
        if aligned is None:
            continue
        frames, wall, success = aligned
        mean, low, high = mean_band(success)
        minutes = wall.mean(axis=0) / 60
        label = f"{group.label} ({success.shape[0]} seeds)"
        for axis, x in ((by_frames, frames), (by_time, minutes)):
            axis.plot(x, mean, marker="o", markersize=3, color=colours(k % 10), label=label)
            axis.fill_between(x, low, high, color=colours(k % 10), alpha=0.18, linewidth=0)
    by_frames.set_xlabel("environment frames")
    by_time.set_xlabel("wall clock (minutes, mean over seeds)")
    by_frames.set_ylabel("held-out success rate")
    for axis in (by_frames, by_time):
        axis.axhline(CONVERGED_SUCCESS, color="grey", linestyle=":", linewidth=1)
        axis.set_ylim(-0.02, 1.02)
        axis.grid(alpha=0.3)
    by_frames.legend(fontsize=7, loc="best")
    figure.suptitle(f"{title}: mean over seeds, 95% bootstrap band")
    figure.tight_layout()
    result = _save(figure, path)
    plt.close(figure)
    return result


def table_chart(groups: list[RowGroup], table: Table, title: str, path: str) -> str:
    """Success rate of every table row with its 95% interval; baselines in grey."""
    plt = _pyplot()
    labels = [s[0] for s in table.success]
    rates = np.array([s[1] for s in table.success])
    errors = np.array([[max(s[1] - s[2], 0) for s in table.success],
                       [max(s[3] - s[1], 0) for s in table.success]])
    colours = ["0.6" if s[4] else "tab:blue" for s in table.success]
    figure, axis = plt.subplots(figsize=(7.5, 0.35 * len(labels) + 1.4))
    positions = np.arange(len(labels))[::-1]
    axis.barh(positions, rates, xerr=errors, color=colours, capsize=3)
    for position, rate, high in zip(positions, rates, errors[1] + rates):
        axis.text(high + 0.01, position, f"{rate:.2f}", va="center", fontsize=7)
    axis.set_yticks(positions, labels, fontsize=8)
    axis.set_xlim(0, 1.08)  # room for the label right of a bar whose interval ends at 1
    axis.set_xlabel("held-out success rate (learned: IQM over seeds; grey: baselines)")
    axis.axvline(CONVERGED_SUCCESS, color="grey", linestyle=":", linewidth=1)
    axis.grid(axis="x", alpha=0.3)
    axis.set_title(title, fontsize=10)
    figure.tight_layout()
    result = _save(figure, path)
    plt.close(figure)
    return result
