"""`sweep` (the tuning protocol): every action-space algorithm on the same kind of grid, on
state, and the configuration each one trains with everywhere else.

Each algorithm gets three learning rates times two values of one knob of its family (n-step
returns for the value learners, epochs per batch for the PPO family): six points, 3 seeds each
under `quick`. `bench.tuning.PICK_RULE` picks one point per algorithm; the table states the
rule and the picks, and `picks.json` beside it is what the tuned studies read.
"""
from __future__ import annotations

from dataclasses import replace
from itertools import product

from marl_arm.bench.plots import lines_against, panels_against
from marl_arm.bench.studies._shared import (
    ACTION_SPACE_ALGOS,
    STATE,
    STATE_PAPER_FRAMES,
    STATE_QUICK_FRAMES,
    scheme,
    state_budgets,
)
from marl_arm.bench.study import (
    DEFAULT_PLOTS,
    HELD_OUT_SEED,
    VALIDATION_SEED,
    RunSpec,
    Study,
)
from marl_arm.bench.tables import FRAMES_TO, ROW, SEEDS, STEPS, SUCCESS, TRAIN_MIN, RowGroup, column
from marl_arm.bench.tuning import PICK_RULE, PICKS_NAME, pick_configurations, picks_note

SWEEP_LRS = (3e-4, 1e-3, 3e-3)  # Adam learning rates: the default and up to a decade above
_VALUE_KNOB = {"n_steps": (1, 3)}        # n-step returns: how far each TD target looks
_POLICY_KNOB = {"ppo_epochs": (4, 10)}   # passes over each batch (Stable-Baselines3's is 10)
_KNOB = {"dqn": _VALUE_KNOB, "iql": _VALUE_KNOB, "vdn": _VALUE_KNOB, "qmix": _VALUE_KNOB,
         "ppo": _POLICY_KNOB, "ippo": _POLICY_KNOB, "mappo": _POLICY_KNOB}
# algo -> {training field: values}: the same search budget (6 points) for every algorithm
GRID = {algo: {"lr": SWEEP_LRS, **_KNOB[algo]} for algo in ACTION_SPACE_ALGOS}
_ALGOS = {"smoke": ("dqn", "vdn"), "quick": ACTION_SPACE_ALGOS, "paper": ACTION_SPACE_ALGOS}


def _points(algo: str, profile: str) -> list[dict]:
    grid = GRID[algo]
    if profile == "smoke":  # the grid's two corners: the pick rule still has a choice
        return [{field: values[k] for field, values in grid.items()} for k in (0, -1)]
    return [dict(zip(grid, values)) for values in product(*grid.values())]


def _label(algo: str, point: dict) -> str:
    return algo + "".join(f" {field}={value:g}" for field, value in point.items())


def _knob(point: dict) -> str:
    """The point's family knob as the plot's lines name it, e.g. "n_steps=3"."""
    return ", ".join(f"{field}={value:g}" for field, value in point.items() if field != "lr")


def _rows(profile: str) -> list[RunSpec]:
    return [RunSpec(_label(algo, point),
                    {"algo": algo, "scheme": scheme(algo), **point, "knob": _knob(point)},
                    dict(algo=algo, **point, **STATE))
            for algo in _ALGOS[profile] for point in _points(algo, profile)]


def success_against_lr(groups: list[RowGroup], table, title: str, path: str) -> str:
    """One panel per algorithm: success and frames to 80% against the learning rate, one line
    per knob value, the pick starred (one line per algorithm for sweeps from before the
    knob)."""
    if not any("knob" in g.columns for g in groups):
        return lines_against("lr", "algo", "Adam learning rate", log_x=True)(groups, table,
                                                                              title, path)
    return panels_against("lr", "knob", "algo", "Adam learning rate", log_x=True,
                          marked=_picked_points)(groups, table, title, path)


def _picked_points(groups: list[RowGroup]) -> dict:
    """algo -> (learning rate, knob) of its pick, as `panels_against` stars it."""
    return {algo: (float(pick["fields"]["lr"]), _knob(pick["fields"]))
            for algo, pick in pick_configurations(groups, GRID).items()}


def _budgets() -> dict:
    budgets = state_budgets(STATE_QUICK_FRAMES, STATE_PAPER_FRAMES)
    return {**budgets, "quick": replace(budgets["quick"], seeds=3),
            "paper": replace(budgets["paper"], seeds=3)}


def evaluations_note(groups: list[RowGroup]) -> str:
    """Which episodes the sweep's runs were evaluated on, read from their final rows: the
    validation episodes, or (runs from before the sweep chose on them) the held-out ones."""
    first_seeds = sorted({row["first_seed"] for g in groups if g.kind == "learned"
                          for row in g.finals if row.get("first_seed") is not None})
    if first_seeds == [VALIDATION_SEED]:
        return (f"Evaluations: validation episodes from seed {VALIDATION_SEED:,}, not the "
                f"held-out episodes from {HELD_OUT_SEED:,} that the tuned studies report, so a "
                f"pick is judged there on episodes it was not chosen on.")
    return (f"Evaluations: episodes from seed {', '.join(f'{s:,}' for s in first_seeds)}; the "
            f"sweep now chooses on validation episodes from {VALIDATION_SEED:,}, apart from the "
            f"held-out ones from {HELD_OUT_SEED:,} that the tuned studies report.")


def picks(groups: list[RowGroup]) -> dict:
    """`picks.json`: the rule and, per algorithm, the point it picked."""
    return {"rule": PICK_RULE, "picks": pick_configurations(groups, GRID)}


STUDY = Study(
    name="sweep", title="Tuning sweep: the same grid for every algorithm",
    budgets=_budgets(), rows=_rows,
    notes=(lambda groups: evaluations_note(groups),
           lambda groups: picks_note(pick_configurations(groups, GRID))),
    exports=((PICKS_NAME, picks),), plots=(*DEFAULT_PLOTS, ("sweep.png", success_against_lr)),
    columns=(ROW, ("algo", column("algo")), ("scheme", column("scheme")), ("lr", column("lr")),
             ("n-step", column("n_steps")), ("PPO epochs", column("ppo_epochs")),
             SUCCESS, STEPS, FRAMES_TO, TRAIN_MIN, SEEDS),
    # picked on validation episodes: the tuned studies' held-out episodes judge the picks
    # without the optimism of having chosen on them
    eval_seed=VALIDATION_SEED)
