"""`pixel-recipe` (the ablation behind the pixel headline): what dqn needs to grasp from the
camera image.

One row per ingredient, each on top of the row before it, all at the same budget and seeds: the
image alone (the small CNN, its linear head, the default camera); a hidden layer in the head (the
control for the next row, whose head has one); the arm's proprioception beside the image
(`pixels_proprio`); the camera narrowed onto the tray; DrQ's random shift of 4 pixels; 3-step
returns; the object probe (a training-only auxiliary loss that predicts the object's offset from
the gripper from the image features, `trainers/object_probe.py`). Two rows add the wrist camera
(`wrist_camera`: a second view, from just above the grasp point looking down) to the 3-step row,
with the proprioception and without it (the image alone, both views). Every row learns from
minibatches of 64 (`Q_PIXEL_BATCH`) and computes in float32: bfloat16 encoders (`--precision
bfloat16`) are 1.6x faster on a CPU with AMX but emulated, and several times slower, on one
without (an AVX2-only EPYC here: decisions.md), so a study declared in bfloat16 would cost hours
more on some of the machines it resumes on. The policy that is evaluated sees the image (and,
where the row says so, the proprioception); no row's policy reads the object's pose (the probe's
row reads it in training only, and its label says so).
"""
from __future__ import annotations

from marl_arm.bench.studies._shared import SMOKE_PIXELS, TASK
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

# The Q-learners' minibatch on pixels: their CNN update is bound by arithmetic (29 of a frame's
# 39 ms at 128), and at 64 dqn ended at 0.765 and 0.75 where 128 ended at 0.775 and 0.78 (the
# headline's recipe on the training objects, seeds 0 and 1, 200 held-out episodes) in 0.49-0.63x
# the wall clock, each run beside three other processes (docs/decisions.md).
Q_PIXEL_BATCH = 64


def _spec(label: str, proprio: bool, head: str, camera: str, shift: int,
          n_steps: int = 1, probe: float = 0.0, wrist: bool = False) -> RunSpec:
    """One row: dqn with the small CNN on the image (and, with `proprio`, the arm's
    proprioception), its head, camera (and, with `wrist`, the wrist camera's view beside it),
    random shift in pixels, n-step returns and the object probe's weight."""
    columns = {"observation": "image + proprioception" if proprio else "image", "head": head,
               "camera": f"{camera} + wrist" if wrist else camera, "shift": shift,
               "n_steps": n_steps, "object_probe": probe}
    train = dict(algo="dqn", model="cnn", obs_type="pixels_proprio" if proprio else "pixels",
                 head=head, camera=camera, augment_pad=shift, n_steps=n_steps,
                 batch_size=Q_PIXEL_BATCH)
    # each absent unless set, so the earlier rows keep the configs their runs recorded
    if probe:
        train["object_probe"] = probe
    if wrist:
        train["wrist_camera"] = True
    return RunSpec(label, columns, train)


TRAY = "image + proprioception, tray camera"
RECIPE = f"{TRAY}, shift 4, 3-step returns"
WRIST = f"{RECIPE}, wrist camera"
WRIST_IMAGE_ONLY = "image, tray and wrist cameras, shift 4, 3-step returns"
_ROWS = [  # each ingredient on top of the row before it
    _spec("image", False, "linear", "wide", 0),
    _spec("image, hidden-layer head", False, "mlp", "wide", 0),
    _spec("image + proprioception", True, "mlp", "wide", 0),
    _spec(TRAY, True, "mlp", "tray", 0),
    _spec(f"{TRAY}, shift 4", True, "mlp", "tray", 4),
    _spec(RECIPE, True, "mlp", "tray", 4, n_steps=3),
    _spec(f"{RECIPE}, object probe in training", True, "mlp", "tray", 4, n_steps=3, probe=1.0),
    _spec(WRIST, True, "mlp", "tray", 4, n_steps=3, wrist=True),  # on top of RECIPE
    _spec(WRIST_IMAGE_ONLY, False, "mlp", "tray", 4, n_steps=3, wrist=True),  # WRIST less proprio
]


def _rows(profile: str) -> list[RunSpec]:
    return list(_ROWS)


def row_training(label: str) -> dict:
    """The training fields of the row `label` (what another study trains as that recipe)."""
    return dict(next(spec for spec in _ROWS if spec.label == label).train)


QUICK_FRAMES = 40_000

# The smoke and quick budgets, also the `pixels` study's: its dqn row is this study's last row,
# trained once for both (`bench/reuse.py`) only while their budgets are the same.
SMOKE_AND_QUICK = {
    "smoke": Budget(seeds=1, final_episodes=2, baseline_episodes=3, train=SMOKE_PIXELS),
    "quick": Budget(seeds=5, final_episodes=100, baseline_episodes=100,
                    train=dict(TASK, frames=QUICK_FRAMES, eval_every=QUICK_FRAMES // 4,
                               eval_episodes=20, buffer_size=QUICK_FRAMES)),
}
_BUDGETS = {
    **SMOKE_AND_QUICK,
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
        Finding("tray camera", TRAY, "image + proprioception"),
        Finding("random shift", f"{TRAY}, shift 4", TRAY),
        Finding("3-step returns", RECIPE, f"{TRAY}, shift 4"),
        Finding("object probe", f"{RECIPE}, object probe in training", RECIPE),
        Finding("wrist camera", WRIST, RECIPE),
        Finding("proprioception beside both views", WRIST, WRIST_IMAGE_ONLY)),),
    columns=(ROW, ("observation", column("observation")), ("head", column("head")),
             ("camera", column("camera")),
             ("shift (px)", column("shift")), ("n-step", column("n_steps")),
             ("object probe", column("object_probe")),
             SUCCESS,
             STEPS, TRAIN_MIN, FRAMES_PER_S, FRAMES_TO, SEEDS))
