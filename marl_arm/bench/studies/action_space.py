"""`action-space` (paper Table 2): one agent for the whole arm or one per joint, on state.

dqn on the single space `Discrete(n**m)`, ppo on the vectorized `MultiDiscrete([n]*m)`, and the
joint-as-agent learners (iql, vdn, qmix, ippo, mappo), every row the same frame budget.

The `demo` profile is the README's first command: dqn, ppo and iql at one learning rate (1e-3,
untuned: the demo trains without the sweep's picks), for a budget at which each learns the cube
(one seed; `make demo`).

Beside the default plots, `improvement.png` sets each row's success interval beside the
probability that one row's runs beat another's, for every pair of rows.
"""
from __future__ import annotations

from marl_arm.bench.plots import improvement_chart
from marl_arm.bench.studies._shared import (
    ACTION_SPACE_ALGOS,
    STATE,
    STATE_PAPER_FRAMES,
    STATE_QUICK_FRAMES,
    TASK,
    action_space_name,
    scheme,
    state_budgets,
)
from marl_arm.bench.study import DEFAULT_PLOTS, Budget, RunSpec, Study
from marl_arm.bench.tables import FRAMES_TO, ROW, SEEDS, STEPS, SUCCESS, TRAIN_MIN, column, paper
from marl_arm.bench.verdicts import Finding, verdict_note

_PAPER = {"dqn": {"steps": 46, "training_h": 7.5}, "ppo": {"steps": 73, "training_h": 13.5}}


FINDINGS = (
    Finding("Table 2, success", "dqn", "ppo"),
    Finding("Table 2, steps", "dqn", "ppo", "mean_success_steps"),
    Finding("one agent or one per joint, value learners", "dqn", "vdn"),
    Finding("one agent or one per joint, policy gradient", "ppo", "mappo"),
)

_DEMO_ALGOS = ("dqn", "ppo", "iql")  # one learner per scheme
_DEMO_FRAMES = 12_000


def _rows(profile: str) -> list[RunSpec]:
    algos = _DEMO_ALGOS if profile == "demo" else ACTION_SPACE_ALGOS
    return [RunSpec(algo, {"scheme": scheme(algo), "action_space": action_space_name(algo, 3)},
                    dict(algo=algo, **STATE), _PAPER.get(algo, {}))
            for algo in algos]


def _budgets() -> dict:
    demo = Budget(seeds=1, final_episodes=100, baseline_episodes=100,
                  train=dict(TASK, frames=_DEMO_FRAMES, eval_every=_DEMO_FRAMES // 4,
                             eval_episodes=20, lr=1e-3))
    return {**state_budgets(STATE_QUICK_FRAMES, STATE_PAPER_FRAMES), "demo": demo}


STUDY = Study(
    name="action-space", title="Action space: one agent or one per joint (paper Table 2)",
    tuned=True, budgets=_budgets(), rows=_rows, notes=(verdict_note(*FINDINGS),),
    columns=(ROW, ("scheme", column("scheme")), ("action space", column("action_space")),
             SUCCESS, STEPS, TRAIN_MIN, FRAMES_TO, SEEDS, ("paper steps", paper("steps")),
             ("paper training (h)", paper("training_h"))),
    plots=(*DEFAULT_PLOTS, ("improvement.png", improvement_chart)))
