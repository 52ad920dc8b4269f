"""`replay` (paper Table 3): dqn with replay on (one or two collector processes, or two
sampling threads) or off, on state; the paper's converging time beside ours."""
from __future__ import annotations

from marl_arm.bench.studies._shared import (
    STATE,
    STATE_PAPER_FRAMES,
    STATE_QUICK_FRAMES,
    state_budgets,
)
from marl_arm.bench.study import RunSpec, Study
from marl_arm.bench.tables import (
    CONVERGED_SUCCESS,
    FRAMES_PER_S,
    FRAMES_TO,
    ROW,
    SEEDS,
    SUCCESS,
    TRAIN_MIN,
    column,
    converge,
    paper,
)
from marl_arm.bench.verdicts import Finding, verdict_note

_ROWS = [
    ("replay, 1 process", {"replay": True, "collectors": 1, "sampling_threads": 0},
     dict(replay=True, workers=1), {"converging_h": 7.5, "threads": 2}),
    ("replay, 2 collector processes", {"replay": True, "collectors": 2, "sampling_threads": 0},
     dict(replay=True, workers=2, num_envs=2), {}),  # the same 4 envs, in 2 processes
    ("replay, 2 sampling threads", {"replay": True, "collectors": 1, "sampling_threads": 2},
     dict(replay=True, prefetch=2), {}),
    ("no replay", {"replay": False, "collectors": 1, "sampling_threads": 0},
     dict(replay=False), {"converging_h": 17, "threads": 1}),
]


def _rows(profile: str) -> list[RunSpec]:
    return [RunSpec(label, columns, dict(algo="dqn", **STATE, **train), paper_figures)
            for label, columns, train, paper_figures in _ROWS]


STUDY = Study(
    name="replay", title="Replay and threads (paper Table 3)",
    tuned=True, budgets=state_budgets(STATE_QUICK_FRAMES, STATE_PAPER_FRAMES), rows=_rows,
    notes=(verdict_note(Finding("Table 3, replay converges sooner", "replay, 1 process",
                                "no replay", "minutes_to_80"),
                        Finding("Table 3, replay learns more", "replay, 1 process", "no replay"),
                        Finding("two collector processes", "replay, 2 collector processes",
                                "replay, 1 process", "frames_per_s"),
                        Finding("two sampling threads", "replay, 2 sampling threads",
                                "replay, 1 process", "frames_per_s")),),
    columns=(ROW, ("replay", column("replay")), ("collector processes", column("collectors")),
             ("sampling threads", column("sampling_threads")), SUCCESS, TRAIN_MIN, FRAMES_PER_S,
             (f"minutes to {CONVERGED_SUCCESS:.0%} (seeds)", converge("wall_s", 60, 1)),
             FRAMES_TO, SEEDS, ("paper converging (h)", paper("converging_h")),
             ("paper threads", paper("threads"))))
