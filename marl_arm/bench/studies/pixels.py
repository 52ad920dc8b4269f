"""`pixels` (beyond the paper): every action-space algorithm on the camera image with the pixel
recipe, so that single, vectorized and joint-as-agent control are compared where the paper made
its claims.

Every row trains the recipe of the headline's pixel row (`headline.PIXEL_ROW`: the small CNN on the
images of the tray camera and the wrist camera, a hidden-layer head, DrQ's random shift of 4
pixels) with 3-step returns where the learner has them (the Q-learners; the PPO learners have GAE
instead) and minibatches of 64 for the Q-learners (the PPO learners keep their own); a row's critic
or mixer reads `state()` where its algorithm does (MAPPO, QMIX), in training only; the policies
evaluated see the images alone.
"""
from __future__ import annotations

from marl_arm.bench.studies._shared import ACTION_SPACE_ALGOS, TASK, scheme
from marl_arm.bench.studies.headline import PIXEL_ROW
from marl_arm.bench.studies.pixel_recipe import SMOKE_AND_QUICK, row_training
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


RECIPE = {k: v for k, v in row_training(PIXEL_ROW).items() if k != "algo"}


def _rows(profile: str) -> list[RunSpec]:
    from marl_arm.trainers import ALGORITHMS
    from marl_arm.trainers.algorithms.q_learning import QLearning
    from marl_arm.trainers.config import shared_options_for

    rows = []
    for algo in _ALGOS[profile]:
        train = {**shared_options_for(algo, RECIPE), "algo": algo}
        if not issubclass(ALGORITHMS[algo], QLearning):
            # the recipe's minibatch is the Q-learners' (their update cost); the PPO family's
            # epochs cost the same per frame at any size, so it keeps its own
            del train["batch_size"]
        rows.append(RunSpec(algo, {"scheme": scheme(algo), "model": train["model"],
                                   "n_steps": train.get("n_steps", "–")}, train))
    return rows


_BUDGETS = {
    **SMOKE_AND_QUICK,
    "paper": Budget(seeds=5, final_episodes=100, baseline_episodes=200,
                    train=dict(TASK, frames=200_000, eval_every=20_000, eval_episodes=20,
                               buffer_size=50_000)),
}

STUDY = Study(
    name="pixels",
    title="Every algorithm on pixels (the small CNN on the tray and wrist cameras' images)",
    budgets=_BUDGETS, rows=_rows,
    notes=(verdict_note(Finding("Table 2 on pixels, success", "dqn", "ppo"),
                        Finding("one agent or one per joint on pixels", "dqn", "vdn")),),
    columns=(ROW, ("scheme", column("scheme")), ("model", column("model")),
             ("n-step", column("n_steps")),
             ("parameters (M)", learned("parameters", 1e6, 3)), SUCCESS, STEPS,
             ("policy ms/step", learned("policy_ms_per_step", 1, 2, median)), TRAIN_MIN,
             FRAMES_PER_S, FRAMES_TO, SEEDS))
