"""`joints` (beyond the paper): dqn on the single space and vdn with one agent per joint for
m = 2..7 joints, where the single space grows as n**m; baselines per joint count.

Beside the default plots, `joints.png` draws success and frames to 80% against m, one line per
scheme and learner."""
from __future__ import annotations

from marl_arm.bench.plots import lines_against
from marl_arm.bench.studies._shared import (
    SMOKE,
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
_PAPER_FRAMES = 200_000
# Frames per run: the state budget, but under quick m = 6 and 7 train twice it. At 30,000 vdn
# reached 80% in 4 and 2 of 5 seeds there (two of m = 7's still rising at 0.70 and 0.35) and dqn
# in none, where every row from m = 3 to 5 converged. Both learners of an m train alike.
_FRAMES = {"smoke": {}, "quick": {6: 2 * STATE_QUICK_FRAMES, 7: 2 * STATE_QUICK_FRAMES},
           "paper": {}}
_BUDGET_FRAMES = {"smoke": SMOKE["frames"], "quick": STATE_QUICK_FRAMES, "paper": _PAPER_FRAMES}


def _rows(profile: str) -> list[RunSpec]:
    rows = []
    for m in _JOINT_COUNTS[profile]:
        frames = _FRAMES[profile].get(m)
        for algo in _ALGOS[profile]:
            columns = {"joints": m, "frames": frames or _BUDGET_FRAMES[profile],
                       "scheme": scheme(algo), "action_space": action_space_name(algo, m)}
            train = dict(algo=algo, num_joints=m, **STATE, **({"frames": frames} if frames else {}))
            rows.append(RunSpec(f"{algo} m={m}", columns, train))
    return rows


STUDY = Study(
    name="joints", title="Scaling with the number of joints (beyond the paper)",
    tuned=True, budgets=state_budgets(STATE_QUICK_FRAMES, _PAPER_FRAMES), rows=_rows,
    baseline_columns={"num_joints": "joints"},
    notes=(verdict_note(*(Finding(f"one agent or one per joint at m={m}", f"dqn m={m}",
                                  f"vdn m={m}") for m in range(2, 8))),),
    columns=(ROW, ("joints", column("joints")), ("scheme", column("scheme")),
             ("action space", column("action_space")),
             ("parameters (M)", learned("parameters", 1e6, 3)),
             ("memory (MB)", learned("megabytes", 1, 2)), ("frames", column("frames")),
             SUCCESS, STEPS, FRAMES_TO, TRAIN_MIN, SEEDS),
    plots=(*DEFAULT_PLOTS,
           ("joints.png", lines_against("joints", "scheme", "number of joints (m)"))))
