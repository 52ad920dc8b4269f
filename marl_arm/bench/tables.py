"""The study tables, computed from `runs.jsonl` rows and nothing else.

Learned rows aggregate their seeds: the success rate's interquartile mean with a stratified
bootstrap 95% interval (`bench.stats`), and per-seed figures (steps, times, frames to converge)
as their IQM or median. Baseline rows give their rate with a Wilson 95% interval over episodes.
"Converging" is the first evaluation during training at or above `CONVERGED_SUCCESS`.
"""
from __future__ import annotations

import csv
import io
import math
from dataclasses import dataclass

import numpy as np

from marl_arm.bench.stats import iqm, stratified_bootstrap_ci
from marl_arm.evaluation import wilson_interval

CONVERGED_SUCCESS = 0.8


@dataclass(frozen=True)
class Table:
    """A study table: headers and rows of display strings, and one number per row to chart."""

    headers: list
    rows: list
    success: list          # (label, value, low, high, is_baseline) per row, for the chart
    notes: list


@dataclass(frozen=True)
class RowGroup:
    """The `runs.jsonl` rows of one table row."""

    label: str
    kind: str              # "learned" or "baseline"
    columns: dict
    paper: dict
    finals: list           # final (or baseline) rows, one per seed
    curves: dict           # seed -> eval rows in frame order

    def values(self, name: str) -> np.ndarray:
        return np.array([np.nan if r.get(name) is None else r[name] for r in self.finals],
                        dtype=float)

    def success(self) -> tuple[float, float, float]:
        """(rate, low, high): IQM over seeds with bootstrap CI, or Wilson over episodes."""
        if self.kind == "baseline":
            successes = [s for r in self.finals for s in r["episode_successes"]]
            low, high = wilson_interval(sum(successes), len(successes))
            return float(np.mean(successes)), low, high
        rates = self.values("success_rate")
        low, high = stratified_bootstrap_ci([rates])
        return iqm(rates), low, high

    def converged(self, field: str) -> list[float]:
        """Per seed, `field` (frames or wall_s) at the first evaluation >= CONVERGED_SUCCESS."""
        return [next((r[field] for r in curve if r["success_rate"] >= CONVERGED_SUCCESS),
                     math.nan) for curve in self.curves.values()]


def group_rows(rows: list[dict]) -> list[RowGroup]:
    """Table rows in the order they first appear (learned rows first, then baselines)."""
    groups: dict = {}
    for row in rows:
        kind = "baseline" if row["kind"] == "baseline" else "learned"
        key = (kind, row["label"], tuple(sorted(row["columns"].items())))
        group = groups.setdefault(key, RowGroup(row["label"], kind, row["columns"],
                                                row.get("paper", {}), [], {}))
        if row["kind"] == "eval":
            group.curves.setdefault(row["seed"], []).append(row)
        else:
            group.finals.append(row)
    ordered = sorted(groups.values(), key=lambda g: g.kind == "baseline")
    for group in ordered:
        for curve in group.curves.values():
            curve.sort(key=lambda r: r["frames"])
    return ordered


# -- cell formatting ------------------------------------------------------------------------
def _num(value, digits: int = 1) -> str:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "–"
    return f"{value:.{digits}f}"


def _success(group: RowGroup) -> str:
    rate, low, high = group.success()
    return f"{rate:.2f} [{low:.2f}, {high:.2f}]"


def _seeds(group: RowGroup) -> str:
    if group.kind == "baseline":
        return f"{sum(len(r['episode_successes']) for r in group.finals)} episodes"
    return str(len(group.finals))


def _converge(field: str, scale: float = 1.0, digits: int = 0):
    def cell(group: RowGroup) -> str:
        if group.kind == "baseline":
            return "–"
        values = np.array(group.converged(field), dtype=float)
        reached = values[~np.isnan(values)]
        if reached.size == 0:
            return f"not reached (0/{values.size})"
        return f"{np.median(reached) / scale:.{digits}f} ({reached.size}/{values.size})"
    return cell


def _learned(name: str, scale: float = 1.0, digits: int = 1, how=iqm):
    def cell(group: RowGroup) -> str:
        if group.kind == "baseline" and name not in ("mean_success_steps",
                                                     "seconds_per_task"):
            return "–"
        values = group.values(name) / scale
        return _num(how(values) if np.isfinite(values).any() else math.nan, digits)
    return cell


def _frames_per_second(group: RowGroup) -> str:
    """Training frames per second of wall clock, mean over seeds (evaluations included)."""
    if group.kind == "baseline":
        return "–"
    return _num(float(np.mean(group.values("frames") / group.values("wall_s"))), 1)


def _column(name: str):
    return lambda group: str(group.columns.get(name, "–"))


def _paper(name: str):
    return lambda group: str(group.paper.get(name, "–"))


def _median(values) -> float:
    values = np.asarray(values, dtype=float)
    values = values[~np.isnan(values)]
    return float(np.median(values)) if values.size else math.nan


_STEPS = ("steps per success", _learned("mean_success_steps"))
_SUCCESS = ("success (IQM, 95% CI)", _success)
_TRAIN_MIN = ("training (min)", _learned("wall_s", 60, 1, np.mean))
_FRAMES_TO = (f"frames to {CONVERGED_SUCCESS:.0%} (seeds)", _converge("frames"))

COLUMNS = {
    "depth": [("row", lambda g: g.label), ("layers", _column("layers")),
              ("parameters (M)", _learned("parameters", 1e6, 2)),
              ("memory (MB)", _learned("megabytes", 1, 1)), _SUCCESS, _STEPS,
              ("policy ms/step", _learned("policy_ms_per_step", 1, 1, _median)),
              ("s per task", _learned("seconds_per_task", 1, 2)),
              ("training frames/s", _frames_per_second), ("seeds", _seeds),
              ("paper memory", _paper("memory")), ("paper steps", _paper("steps")),
              ("paper policy s/step", _paper("policy_s")), ("paper s/task", _paper("task_s"))],
    "action-space": [("row", lambda g: g.label), ("scheme", _column("scheme")),
                     ("action space", _column("action_space")), _SUCCESS, _STEPS, _TRAIN_MIN,
                     _FRAMES_TO, ("seeds", _seeds), ("paper steps", _paper("steps")),
                     ("paper training (h)", _paper("training_h"))],
    "replay": [("row", lambda g: g.label), ("replay", _column("replay")),
               ("collector processes", _column("collectors")),
               ("sampling threads", _column("sampling_threads")), _SUCCESS, _TRAIN_MIN,
               (f"minutes to {CONVERGED_SUCCESS:.0%} (seeds)", _converge("wall_s", 60, 1)),
               _FRAMES_TO, ("seeds", _seeds), ("paper converging (h)", _paper("converging_h")),
               ("paper threads", _paper("threads"))],
    "joints": [("row", lambda g: g.label), ("joints", _column("joints")),
               ("scheme", _column("scheme")), ("action space", _column("action_space")),
               ("parameters (M)", _learned("parameters", 1e6, 3)),
               ("memory (MB)", _learned("megabytes", 1, 2)), _SUCCESS, _STEPS, _FRAMES_TO,
               _TRAIN_MIN, ("seeds", _seeds)],
    "sweep": [("row", lambda g: g.label), ("algo", _column("algo")), ("scheme", _column("scheme")),
              ("lr", _column("lr")), _SUCCESS, _STEPS, _FRAMES_TO, _TRAIN_MIN, ("seeds", _seeds)],
    "pixels": [("row", lambda g: g.label), ("scheme", _column("scheme")),
               ("model", _column("model")), ("parameters (M)", _learned("parameters", 1e6, 3)),
               _SUCCESS, _STEPS, ("policy ms/step", _learned("policy_ms_per_step", 1, 2, _median)),
               _TRAIN_MIN, ("training frames/s", _frames_per_second), _FRAMES_TO,
               ("seeds", _seeds)],
}


def build_table(study: str, rows: list[dict]) -> Table:
    """The table of `study` from its `runs.jsonl` rows."""
    columns = COLUMNS[study]
    groups = group_rows(rows)
    body = [[cell(group) for _, cell in columns] for group in groups]
    success = [(_chart_label(group), *group.success(), group.kind == "baseline")
               for group in groups]
    notes = [f"Success: learned rows give the interquartile mean over seeds of each run's final "
             f"held-out evaluation with a stratified-bootstrap 95% interval; baseline rows the "
             f"rate over episodes with a Wilson 95% interval. Converging: the first evaluation "
             f"during training with success >= {CONVERGED_SUCCESS:.0%} (median over the seeds "
             f"that reached it)."]
    notes += [note(groups) for note in EXTRA_NOTES.get(study, ())]
    return Table([name for name, _ in columns], body, success, notes)


def _best_learning_rates(groups: list[RowGroup]) -> str:
    """The sweep's verdict: each algorithm's learning rate with the highest success IQM."""
    best: dict = {}
    for group in groups:
        if group.kind == "learned":
            algo, rate = group.columns["algo"], group.success()[0]
            if algo not in best or rate > best[algo][1]:
                best[algo] = (group.columns["lr"], rate)
    return "Best learning rate per algorithm (success IQM): " + ", ".join(
        f"{algo} {lr} ({rate:.2f})" for algo, (lr, rate) in best.items()) + "."


EXTRA_NOTES = {"sweep": (_best_learning_rates,)}  # study -> notes computed from its row groups


def _chart_label(group: RowGroup) -> str:
    extra = "".join(f" {k}={v}" for k, v in group.columns.items()) if group.kind == "baseline" \
        else ""
    return group.label + extra


def table_markdown(table: Table) -> str:
    lines = ["| " + " | ".join(table.headers) + " |",
             "|" + "---|" * len(table.headers)]
    lines += ["| " + " | ".join(row) + " |" for row in table.rows]
    return "\n".join(lines) + "\n\n" + "\n".join(table.notes) + "\n"


def table_csv(table: Table) -> str:
    stream = io.StringIO()
    writer = csv.writer(stream, lineterminator="\n")
    writer.writerow(table.headers)
    writer.writerows(table.rows)
    return stream.getvalue()
