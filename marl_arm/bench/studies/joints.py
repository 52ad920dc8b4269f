"""`joints` (beyond the paper): dqn on the single space and vdn with one agent per joint for
m = 2..7 joints, where the single space grows as n**m; baselines per joint count.

Beside the default plots, `joints.png` draws success and frames to 80% against m, one line per
scheme and learner."""
from __future__ import annotations

from marl_arm.bench.plots import lines_against
from marl_arm.bench.studies._shared import (
    STATE,
    STATE_QUICK_FRAMES,
    action_space_name,
    scheme,
    state_budgets,
)
from marl_arm.bench.study import DEFAULT_PLOTS, RunSpec, Study
from marl_arm.bench.tables import FRAMES_TO, ROW, SEEDS, STEPS, SUCCESS, TRAIN_MIN, column, learned
from marl_arm.bench.verdicts import Finding, verdict_note

_JOINT_COUNTS = {"smoke": (2, 7), "quick": (2, 3, 4, 5, 6, 7), "paper": (2, 3, 4, 5, 6, 7)}
_ALGOS = {"smoke": ("dqn", "vdn"), "quick": ("dqn", "vdn"), "paper": ("dqn", "ppo", "vdn", "mappo")}


def _rows(profile: str) -> list[RunSpec]:
    return [RunSpec(f"{algo} m={m}", {"joints": m, "scheme": scheme(algo),
                                      "action_space": action_space_name(algo, m)},
                    dict(algo=algo, num_joints=m, **STATE))
            for m in _JOINT_COUNTS[profile] for algo in _ALGOS[profile]]


STUDY = Study(
    name="joints", title="Scaling with the number of joints (beyond the paper)",
    tuned=True, budgets=state_budgets(STATE_QUICK_FRAMES, 200_000), rows=_rows,
    baseline_columns={"num_joints": "joints"},
    notes=(verdict_note(*(Finding(f"one agent or one per joint at m={m}", f"dqn m={m}",
                                  f"vdn m={m}") for m in range(2, 8))),),
    columns=(ROW, ("joints", column("joints")), ("scheme", column("scheme")),
             ("action space", column("action_space")),
             ("parameters (M)", learned("parameters", 1e6, 3)),
             ("memory (MB)", learned("megabytes", 1, 2)), SUCCESS, STEPS, FRAMES_TO, TRAIN_MIN,
             SEEDS),
    plots=(*DEFAULT_PLOTS,
           ("joints.png", lines_against("joints", "scheme", "number of joints (m)"))))
