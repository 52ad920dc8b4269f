"""The study tables, computed from `runs.jsonl` rows and nothing else, and the column builders
that study declarations (`marl_arm/bench/studies/`) pick their columns from.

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

from marl_arm.bench.stats import iqm, iqm_cut, iqm_interval
from marl_arm.evaluation import wilson_interval

CONVERGED_SUCCESS = 0.8


@dataclass(frozen=True)
class Table:
    """A study table: headers and rows of display strings, and one number per row to chart."""

    headers: list
    rows: list
    success: list          # (label, value, low, high, is_baseline) per row, for the chart
    notes: list
    episodes: str = "held-out"  # what the runs were evaluated on (`Study.episodes`)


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
        return iqm_interval(self.values("success_rate"))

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


# -- column builders: each returns `cell(RowGroup) -> str` -----------------------------------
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


def converge(field: str, scale: float = 1.0, digits: int = 0):
    """Median over the seeds that reached `CONVERGED_SUCCESS` of `field` (frames or wall_s)
    at that point, divided by `scale`, with how many seeds reached it."""
    def cell(group: RowGroup) -> str:
        if group.kind == "baseline":
            return "–"
        values = np.array(group.converged(field), dtype=float)
        reached = values[~np.isnan(values)]
        if reached.size == 0:
            return f"not reached (0/{values.size})"
        return f"{np.median(reached) / scale:.{digits}f} ({reached.size}/{values.size})"
    return cell


def learned(name: str, scale: float = 1.0, digits: int = 1, how=iqm):
    """`how` (IQM by default) over seeds of the final rows' `name`, divided by `scale`, with
    "(k/n)" when only k of a row's n seeds have a value (steps per success of a seed that
    never succeeded); only steps and time per task are shown for baselines."""
    def cell(group: RowGroup) -> str:
        if group.kind == "baseline" and name not in ("mean_success_steps",
                                                     "seconds_per_task"):
            return "–"
        values = group.values(name) / scale
        finite = np.isfinite(values)
        text = _num(how(values) if finite.any() else math.nan, digits)
        if group.kind == "learned" and finite.any() and not finite.all():
            text += f" ({int(finite.sum())}/{values.size})"
        return text
    return cell


def evaluation_success(group: RowGroup, name: str) -> tuple[float, float, float] | None:
    """(IQM, low, high) over seeds of the success rate of the runs' extra final evaluation
    `name` (`Study.evaluations`); None for a row without it (a baseline)."""
    rates = [r.get("evaluations", {}).get(name, {}).get("success_rate") for r in group.finals]
    if group.kind == "baseline" or None in rates or not rates:
        return None
    return iqm_interval(np.array(rates, dtype=float))


def evaluated_on(name: str):
    """The success of the runs' extra final evaluation `name`: IQM [95% CI] over seeds."""
    def cell(group: RowGroup) -> str:
        success = evaluation_success(group, name)
        return "–" if success is None else "{:.2f} [{:.2f}, {:.2f}]".format(*success)
    return cell


def _frames_per_second(group: RowGroup) -> str:
    """Training frames per second of wall clock, mean over seeds (evaluations included)."""
    if group.kind == "baseline":
        return "–"
    return _num(float(np.mean(group.values("frames") / group.values("wall_s"))), 1)


def column(name: str):
    """The row's declared column `name` (from its `RunSpec.columns`)."""
    return lambda group: str(group.columns.get(name, "–"))


def paper(name: str):
    """The paper's figure `name` for the row (from its `RunSpec.paper`)."""
    return lambda group: str(group.paper.get(name, "–"))


def median(values) -> float:
    """Median of the finite `values`; NaN when there is none."""
    values = np.asarray(values, dtype=float)
    values = values[~np.isnan(values)]
    return float(np.median(values)) if values.size else math.nan


ROW = ("row", lambda group: group.label)
SUCCESS = ("success (IQM, 95% CI)", _success)
STEPS = ("steps per success", learned("mean_success_steps"))
TRAIN_MIN = ("training (min)", learned("wall_s", 60, 1, np.mean))
FRAMES_TO = (f"frames to {CONVERGED_SUCCESS:.0%} (seeds)", converge("frames"))
FRAMES_PER_S = ("training frames/s", _frames_per_second)
SEEDS = ("seeds", _seeds)


def common_note(episodes: str, groups: list[RowGroup]) -> str:
    """How every table's success and converging columns are computed, its runs evaluated on
    `episodes` ("held-out" or "validation"): what the interquartile mean is at the learned rows'
    numbers of seeds, and how many episodes their training-time evaluations had."""
    learned_groups = [group for group in groups if group.kind == "learned"]
    seeds = sorted({len(group.finals) for group in learned_groups})
    kept = "; ".join(_iqm_keeps(n) for n in seeds)
    sizes = sorted({row["episodes"] for group in learned_groups
                    for curve in group.curves.values() for row in curve if "episodes" in row})
    of = (f" (of {' or '.join(str(n) for n in sizes)} episodes, so a first crossing is a "
          f"noisy one)" if sizes else "")
    return (f"Success: learned rows give the interquartile mean over seeds of each run's "
            f"final evaluation on the {episodes} episodes{f' ({kept})' if kept else ''} with a "
            f"stratified-bootstrap 95% interval (rliable); baseline rows the rate over episodes "
            f"with a Wilson 95% interval (scipy). Converging: the first evaluation during "
            f"training{of} with success >= {CONVERGED_SUCCESS:.0%} (median over the seeds that "
            f"reached it).")


def _iqm_keeps(seeds: int) -> str:
    """What rliable's IQM of `seeds` values averages (`stats.iqm_cut` dropped at each end)."""
    cut = iqm_cut(seeds)
    if cut == 0:
        return f"at {seeds} seeds the plain mean"
    return f"at {seeds} seeds the mean of the middle {seeds - 2 * cut}"


def build_table(study, rows: list[dict]) -> Table:
    """The table of `study` (a `bench.study.Study`) from its `runs.jsonl` rows."""
    groups = group_rows(rows)
    body = [[cell(group) for _, cell in study.columns] for group in groups]
    success = [(_chart_label(group), *group.success(), group.kind == "baseline")
               for group in groups]
    notes = [common_note(study.episodes, groups)] + [note(groups) for note in study.notes]
    return Table([name for name, _ in study.columns], body, success, notes, study.episodes)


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
