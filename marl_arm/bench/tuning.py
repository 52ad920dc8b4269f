"""The tuning protocol: the sweep's rule for picking each algorithm's configuration, and the
picks that the other state studies train with.

The `sweep` study trains every algorithm on the same kind of grid (`sweep.GRID`: three learning
rates times one knob of its family, 3 seeds a point) and writes `picks.json` beside its table:
per algorithm, the grid point chosen by `PICK_RULE`. A study declared `tuned` trains its quick
and paper runs on state with those picks (`read_picks`), so that no study runs an untuned
default, and at other seeds than the sweep's (`TUNED_FIRST_SEED`); a row's own fields still win
(the replay study's buffer, say).
"""
from __future__ import annotations

import json
import os
import sys

import numpy as np

from marl_arm.bench.stats import iqm
from marl_arm.bench.tables import RowGroup

PICKS_NAME = "picks.json"
TUNED_PROFILES = ("quick", "paper")  # smoke and demo runs keep the defaults: no sweep needed
# The seeds of the runs that train with the picks: other training runs than the sweep's (seeds
# 0, 1, ...), so that the seeds a point was picked on, whose luck the pick rewards, are not the
# seeds a tuned study reports.
TUNED_FIRST_SEED = 100
PICK_TOLERANCE = 0.02  # success IQMs this close to the best count as a tie
# IQMs are means of episode fractions (multiples of 1/300 at 3 seeds of 100 episodes), so two
# exactly PICK_TOLERANCE apart can differ by a hair more in floating point: this much slack
# makes "within" include the edge whatever the rounding.
_ROUNDING_SLACK = 1e-9
PICK_RULE = (f"each algorithm's grid point with the highest final success IQM; points within "
             f"{PICK_TOLERANCE} of it count as tied, and the tie goes to the one first in the "
             f"grid's order (the default learning rate and the cheaper knob value first)")
# Where the committed sweep lives, for runs written elsewhere (`--out`) that have none.
COMMITTED_RESULTS = os.path.join(os.path.dirname(os.path.dirname(os.path.dirname(
    os.path.abspath(__file__)))), "results")


def pick_configurations(groups: list[RowGroup], grid: dict) -> dict:
    """algo -> {"fields": {field: value}, "label", "success_iqm", "training_min", "evidence"}:
    the point `PICK_RULE` chooses among the learned rows of each algorithm of `grid` (algo ->
    {field: values}), taken in the grid's order; a row's grid fields are read from its columns
    (missing: not swept there). "evidence" is what the choice was made on (`_evidence`)."""
    picks = {}
    for algo, fields in grid.items():
        points = sorted((g for g in groups if g.kind == "learned"
                         and g.columns.get("algo") == algo),
                        key=lambda g: _grid_position(g.columns, fields))
        if not points:
            continue
        scores = [iqm(g.values("success_rate")) for g in points]  # no interval: a point each
        minutes = [float(np.mean(g.values("wall_s"))) / 60 for g in points]
        # the first tied point: wall clock would be a noisier tie-break on a shared machine
        chosen = next(k for k, score in enumerate(scores)
                      if max(scores) - score <= PICK_TOLERANCE + _ROUNDING_SLACK)
        columns = points[chosen].columns
        picks[algo] = {"fields": {f: _value(columns[f]) for f in fields if f in columns},
                       "label": points[chosen].label, "success_iqm": round(scores[chosen], 4),
                       "training_min": round(minutes[chosen], 2),
                       "evidence": _evidence(points, fields)}
    return picks


def _evidence(points: list[RowGroup], fields: dict) -> dict:
    """What one algorithm's pick was chosen among: {"points": grid points with runs,
    "grid_points": points in its grid, "seeds": the fewest seeds of a point, "first_seeds": the
    first episode seed of their final evaluations}."""
    return {"points": len(points), "grid_points": int(np.prod([len(v) for v in fields.values()])),
            "seeds": min(len(g.finals) for g in points),
            "first_seeds": sorted({row["first_seed"] for g in points for row in g.finals
                                   if row.get("first_seed") is not None})}


def pick_problems(picks: dict, seeds: int, first_seed: int) -> dict:
    """algo -> why its pick in `picks` (`pick_configurations`'s) is not a sound one for a tuned
    study: chosen among part of its grid, at fewer than `seeds` seeds a point, or on other
    episodes than the sweep's `first_seed` onwards (the held-out episodes the tuned studies
    report, say); algorithms whose picks are sound are left out."""
    problems = {}
    for algo, pick in picks.items():
        evidence = pick.get("evidence")
        if evidence is None:
            problems[algo] = "its pick records no evidence (a sweep table drawn before it did)"
        elif evidence["points"] < evidence["grid_points"]:
            problems[algo] = (f"picked among {evidence['points']} of its "
                              f"{evidence['grid_points']} grid points")
        elif evidence["seeds"] < seeds:
            problems[algo] = f"picked on {evidence['seeds']} seeds a point, not {seeds}"
        elif evidence["first_seeds"] != [first_seed]:
            problems[algo] = (f"picked on episodes from seed "
                              f"{', '.join(f'{s:,}' for s in evidence['first_seeds'])}, not "
                              f"the sweep's from {first_seed:,}")
    return problems


def _grid_position(columns: dict, fields: dict) -> tuple:
    """Where a row lies in the grid's order: the index of each of its field values."""
    return tuple(values.index(_value(columns[f])) if f in columns and _value(columns[f])
                 in values else len(values) for f, values in fields.items())


def _value(cell):
    """A grid field from a row's column: older sweeps wrote the learning rate as a string."""
    return float(cell) if isinstance(cell, str) else cell


def picks_note(picks: dict) -> str:
    """The sweep table's line stating the rule and what it picked."""
    chosen = "; ".join(f"{algo}: {', '.join(f'{k} {v:g}' for k, v in p['fields'].items())} "
                       f"({p['success_iqm']:.2f})" for algo, p in picks.items())
    return f"Picks ({PICK_RULE}; every tuned study trains with them): {chosen}."


def picks_path(out: str) -> str:
    """`<out>/sweep/picks.json`, or the committed one when `out` holds no sweep."""
    here = os.path.join(out, "sweep", PICKS_NAME)
    committed = os.path.join(COMMITTED_RESULTS, "sweep", PICKS_NAME)
    return here if os.path.exists(here) or not os.path.exists(committed) else committed


def _sweep_meta(sweep_dir: str) -> dict:
    """The sweep's `meta.json` in `sweep_dir` ({} when there is none)."""
    path = os.path.join(sweep_dir, "meta.json")
    if not os.path.exists(path):
        return {}
    with open(path) as stream:
        return json.load(stream)


def read_picks(out: str, study: str, algos: list[str], strict: bool = False) -> dict:
    """algo -> the training fields the sweep picked, for each of `algos`; a `ValueError` when
    the sweep has no picks or lacks one of them, and, with `strict` (what a study trains
    with), when a pick is not sound (`pick_problems`). Says on stderr which sweep they come
    from, when that sweep is stale, and (without `strict`) what is wrong with a pick."""
    from marl_arm.bench.freshness import study_staleness
    from marl_arm.bench.studies import get_study

    path = picks_path(out)
    if not os.path.exists(path):
        raise ValueError(f"study {study!r} trains with the sweep's picks and there is no {path}: "
                         f"run `marl-arm bench sweep --profile quick` first")
    meta = _sweep_meta(os.path.dirname(path))
    profile = meta.get("profile")
    if profile not in TUNED_PROFILES:
        raise ValueError(f"study {study!r} trains with the sweep's picks, and {path} comes from "
                         f"its {profile!r} profile: rerun the sweep under one of "
                         f"{TUNED_PROFILES}")
    if meta.get("unfinished_runs"):  # a point scored on the seeds that did not diverge
        runs = ", ".join(f"{run['label']!r} seed {run['seed']}" for run in meta["unfinished_runs"])
        raise ValueError(f"study {study!r} trains with the sweep's picks, and the sweep has "
                         f"runs that did not finish ({runs}): run `marl-arm bench sweep "
                         f"--profile {profile}` again first")
    with open(path) as stream:
        picks = json.load(stream)["picks"]
    missing = sorted(algo for algo in set(algos)
                     if algo not in picks or not picks[algo]["fields"])
    if missing:
        raise ValueError(f"study {study!r} needs the sweep's picks for {missing}; {path} has "
                         f"{sorted(a for a in picks if picks[a]['fields'])}: rerun the sweep "
                         f"with them")
    sweep = get_study("sweep")
    problems = pick_problems({algo: picks[algo] for algo in set(algos)},
                             sweep.budget(profile).seeds, sweep.eval_seed)
    if problems:
        why = "; ".join(f"{algo}: {problem}" for algo, problem in sorted(problems.items()))
        advice = (f"run `marl-arm bench sweep --profile {profile} --rerun-stale` to the end "
                  f"(or redraw an older table with `marl-arm plot sweep`)")
        if strict:
            raise ValueError(f"study {study!r} trains with the sweep's picks, and {path} has "
                             f"unsound ones ({why}): {advice}")
        print(f"marl-arm bench: the picks of {path} are not sound ({why}); training {study} "
              f"would refuse them: {advice}", file=sys.stderr)
    stale = study_staleness(os.path.dirname(path))
    print(f"marl-arm bench: {study} trains with the picks of {path}"
          + (f" (stale: {stale})" if stale else ""), file=sys.stderr)
    return {algo: picks[algo]["fields"] for algo in algos}
