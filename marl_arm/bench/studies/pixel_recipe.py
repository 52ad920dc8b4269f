"""`pixel-recipe` (the ablation behind the pixel headline): what dqn needs to grasp from the
camera image.

One row per ingredient, all at the same budget and seeds: the image alone (the small CNN, its
linear head, the default camera); a hidden layer in the head (the control for the next row,
whose head has one); the arm's proprioception beside the image (`pixels_proprio`); then, with
it, the camera narrowed onto the tray, and DrQ's random shift. The policy that is evaluated sees
the image (and, where the row says so, the proprioception); no row reads the object's pose.
"""
from __future__ import annotations

from marl_arm.bench.studies._shared import SMOKE, TASK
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
)
from marl_arm.bench.verdicts import Finding, verdict_note

IMAGE = dict(obs_type="pixels", model="cnn")
WITH_PROPRIO = dict(obs_type="pixels_proprio", model="cnn")
_ROWS = [  # label, what the table says of it, training fields
    ("image", {"observation": "image", "head": "linear", "camera": "wide", "shift": 0}, IMAGE),
    ("image, hidden-layer head", {"observation": "image", "head": "mlp", "camera": "wide",
                                  "shift": 0}, dict(IMAGE, head="mlp")),
    ("image + proprioception", {"observation": "image + proprioception", "head": "mlp",
                                "camera": "wide", "shift": 0}, WITH_PROPRIO),
    ("image + proprioception, tray camera", {"observation": "image + proprioception",
                                             "head": "mlp", "camera": "tray", "shift": 0},
     dict(WITH_PROPRIO, camera="tray")),
    ("image + proprioception, shift 4", {"observation": "image + proprioception",
                                         "head": "mlp", "camera": "wide", "shift": 4},
     dict(WITH_PROPRIO, augment_pad=4)),
]


def _rows(profile: str) -> list[RunSpec]:
    return [RunSpec(label, columns, dict(algo="dqn", **train)) for label, columns, train in _ROWS]


QUICK_FRAMES = 40_000  # about 25 minutes a run on one core of the 2-core machine

_BUDGETS = {
    "smoke": Budget(seeds=1, final_episodes=2, baseline_episodes=3,
                    train={**SMOKE, "image_size": 32, "batch_size": 4, "eval_episodes": 1}),
    "quick": Budget(seeds=5, final_episodes=100, baseline_episodes=100,
                    train=dict(TASK, frames=QUICK_FRAMES, eval_every=QUICK_FRAMES // 4,
                               eval_episodes=20, buffer_size=QUICK_FRAMES)),
    "paper": Budget(seeds=5, final_episodes=200, baseline_episodes=200,
                    train=dict(TASK, frames=100_000, eval_every=10_000, eval_episodes=50,
                               buffer_size=100_000)),
}

STUDY = Study(
    name="pixel-recipe", title="What dqn needs to grasp from the image", budgets=_BUDGETS,
    rows=_rows,
    notes=(verdict_note(
        Finding("hidden-layer head", "image, hidden-layer head", "image"),
        Finding("proprioception", "image + proprioception", "image, hidden-layer head"),
        Finding("tray camera", "image + proprioception, tray camera", "image + proprioception"),
        Finding("random shift", "image + proprioception, shift 4", "image + proprioception")),),
    columns=(ROW, ("observation", column("observation")), ("head", column("head")),
             ("camera", column("camera")),
             ("shift (px)", column("shift")), SUCCESS, STEPS, TRAIN_MIN, FRAMES_PER_S,
             FRAMES_TO, SEEDS))
