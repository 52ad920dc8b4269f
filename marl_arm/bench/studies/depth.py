"""`depth` (paper Table 1): dqn on pixels with ResNet-18, -34 and -50 encoders.

Reports each network's size and memory, its policy time per step and time per task beside the
paper's, and the success its depth buys at the budget.
"""
from __future__ import annotations

from marl_arm.bench.studies._shared import SMOKE, TASK
from marl_arm.bench.study import Budget, RunSpec, Study
from marl_arm.bench.tables import (
    FRAMES_PER_S,
    ROW,
    SEEDS,
    STEPS,
    SUCCESS,
    column,
    learned,
    median,
    paper,
)
from marl_arm.bench.verdicts import Finding, verdict_note

_PAPER = {18: {"memory": "34.8m", "steps": 59, "policy_s": 0.82, "task_s": 48.48},
          34: {"memory": "67.2m", "steps": 46, "policy_s": 1.13, "task_s": 51.98},
          50: {"memory": "112m (52 layers)", "steps": 41, "policy_s": 1.35, "task_s": 55.35}}


def _rows(profile: str) -> list[RunSpec]:
    return [RunSpec(f"resnet{layers}", {"layers": layers},
                    dict(algo="dqn", obs_type="pixels", model=f"resnet{layers}"), _PAPER[layers])
            for layers in (18, 34, 50)]


_BUDGETS = {
    "smoke": Budget(seeds=1, final_episodes=2, baseline_episodes=3,
                    train={**SMOKE, "image_size": 16, "batch_size": 4, "eval_episodes": 1}),
    "quick": Budget(seeds=5, final_episodes=10, baseline_episodes=100,
                    train=dict(TASK, frames=1000, frames_per_batch=200, eval_every=500,
                               eval_episodes=5, batch_size=16, updates_per_batch=2,
                               buffer_size=1000)),
    "paper": Budget(seeds=5, final_episodes=100, baseline_episodes=200,
                    train=dict(TASK, frames=200_000, eval_every=20_000, eval_episodes=20,
                               buffer_size=50_000)),
}

STUDY = Study(
    name="depth", title="Network depth on pixels (paper Table 1)", budgets=_BUDGETS, rows=_rows,
    notes=(verdict_note(
        Finding("Table 1, deeper takes fewer steps", "resnet50", "resnet18", "mean_success_steps"),
        Finding("Table 1, shallower finishes a task sooner", "resnet18", "resnet50",
                "seconds_per_task")),),
    columns=(ROW, ("layers", column("layers")),
             ("parameters (M)", learned("parameters", 1e6, 2)),
             ("memory (MB)", learned("megabytes", 1, 1)), SUCCESS, STEPS,
             ("policy ms/step", learned("policy_ms_per_step", 1, 1, median)),
             ("s per task", learned("seconds_per_task", 1, 2)), FRAMES_PER_S, SEEDS,
             ("paper memory", paper("memory")), ("paper steps", paper("steps")),
             ("paper policy s/step", paper("policy_s")), ("paper s/task", paper("task_s"))))
