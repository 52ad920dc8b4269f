"""`pixels` (beyond the paper): every action-space algorithm on pixels with the small CNN."""
from __future__ import annotations

from marl_arm.bench.studies._shared import ACTION_SPACE_ALGOS, SMOKE, TASK, scheme
from marl_arm.bench.study import Budget, RunSpec, Study
from marl_arm.bench.tables import (
    FRAMES_PER_S,
    FRAMES_TO,
    ROW,
    SEEDS,
    STEPS,
    SUCCESS,
    TRAIN_MIN,
    column,
    learned,
    median,
)
from marl_arm.bench.verdicts import Finding, verdict_note

_ALGOS = {"smoke": ("dqn", "mappo"), "quick": ACTION_SPACE_ALGOS, "paper": ACTION_SPACE_ALGOS}


def _rows(profile: str) -> list[RunSpec]:
    return [RunSpec(algo, {"scheme": scheme(algo), "model": "cnn"},
                    dict(algo=algo, obs_type="pixels", model="cnn"))
            for algo in _ALGOS[profile]]


_BUDGETS = {
    "smoke": Budget(seeds=1, final_episodes=2, baseline_episodes=3,
                    train={**SMOKE, "image_size": 32, "batch_size": 4, "eval_episodes": 1}),
    "quick": Budget(seeds=3, final_episodes=50, baseline_episodes=100,
                    train=dict(TASK, frames=5000, eval_every=1250, eval_episodes=10,
                               buffer_size=5000)),
    "paper": Budget(seeds=5, final_episodes=100, baseline_episodes=200,
                    train=dict(TASK, frames=200_000, eval_every=20_000, eval_episodes=20,
                               buffer_size=50_000)),
}

STUDY = Study(
    name="pixels", title="Every algorithm on pixels (small CNN)", budgets=_BUDGETS, rows=_rows,
    notes=(verdict_note(Finding("Table 2 on pixels, success", "dqn", "ppo"),
                        Finding("one agent or one per joint on pixels", "dqn", "vdn")),),
    columns=(ROW, ("scheme", column("scheme")), ("model", column("model")),
             ("parameters (M)", learned("parameters", 1e6, 3)), SUCCESS, STEPS,
             ("policy ms/step", learned("policy_ms_per_step", 1, 2, median)), TRAIN_MIN,
             FRAMES_PER_S, FRAMES_TO, SEEDS))
