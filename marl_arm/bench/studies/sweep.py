"""`sweep`: every action-space algorithm at each learning rate of `SWEEP_LRS`, the same grid for
each, on state; a note names each algorithm's best rate."""
from __future__ import annotations

from dataclasses import replace

from marl_arm.bench.studies._shared import ACTION_SPACE_ALGOS, STATE, scheme, state_budgets
from marl_arm.bench.study import RunSpec, Study
from marl_arm.bench.tables import FRAMES_TO, ROW, SEEDS, STEPS, SUCCESS, TRAIN_MIN, RowGroup, column

SWEEP_LRS = (1e-4, 3e-4, 1e-3)  # Adam learning rates; 3e-4 is the default of every other study
_ALGOS = {"smoke": ("dqn", "vdn"), "quick": ACTION_SPACE_ALGOS, "paper": ACTION_SPACE_ALGOS}


def _rows(profile: str) -> list[RunSpec]:
    lrs = SWEEP_LRS[::2] if profile == "smoke" else SWEEP_LRS
    return [RunSpec(f"{algo} lr={lr:g}", {"algo": algo, "scheme": scheme(algo), "lr": f"{lr:g}"},
                    dict(algo=algo, lr=lr, **STATE))
            for algo in _ALGOS[profile] for lr in lrs]


def _budgets() -> dict:
    budgets = state_budgets(15_000, 300_000)
    return {**budgets, "quick": replace(budgets["quick"], seeds=2),
            "paper": replace(budgets["paper"], seeds=3)}


def best_learning_rates(groups: list[RowGroup]) -> str:
    """The sweep's verdict: each algorithm's learning rate with the highest success IQM."""
    best: dict = {}
    for group in groups:
        if group.kind == "learned":
            algo, rate = group.columns["algo"], group.success()[0]
            if algo not in best or rate > best[algo][1]:
                best[algo] = (group.columns["lr"], rate)
    return "Best learning rate per algorithm (success IQM): " + ", ".join(
        f"{algo} {lr} ({rate:.2f})" for algo, (lr, rate) in best.items()) + "."


STUDY = Study(
    name="sweep", title="Learning-rate sweep: the same grid for every algorithm",
    budgets=_budgets(), rows=_rows, notes=(best_learning_rates,),
    columns=(ROW, ("algo", column("algo")), ("scheme", column("scheme")), ("lr", column("lr")),
             SUCCESS, STEPS, FRAMES_TO, TRAIN_MIN, SEEDS))
