"""`pixel-recipe` (the ablation behind the pixel headline): what dqn needs to grasp from the
camera image.

One row per ingredient, each on top of the row before it, all at the same budget and seeds: the
image alone (the small CNN, its linear head, the default camera); a hidden layer in the head (the
control for the next row, whose head has one); the arm's proprioception beside the image
(`pixels_proprio`); the camera narrowed onto the tray; DrQ's random shift of 4 pixels; 3-step
returns. Every row runs its encoder in bfloat16 but the last, the float32 control of the tray
row, which measures what bfloat16 costs in success (its speed is measured side by side, in
`results/speed/precision/`). The policy that is evaluated sees the image (and, where the row
says so, the proprioception); no row reads the object's pose.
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

FAST = "bfloat16"  # every row's encoder arithmetic but the control's (1.6x dqn's frames/s)


def _spec(label: str, proprio: bool, head: str, camera: str, shift: int, n_steps: int = 1,
          precision: str = FAST) -> RunSpec:
    """One row: dqn with the small CNN on the image (and, with `proprio`, the arm's
    proprioception), its head, camera, random shift in pixels, n-step returns and encoder
    precision."""
    columns = {"observation": "image + proprioception" if proprio else "image", "head": head,
               "camera": camera, "shift": shift, "n_steps": n_steps, "precision": precision}
    train = dict(algo="dqn", model="cnn", obs_type="pixels_proprio" if proprio else "pixels",
                 head=head, camera=camera, augment_pad=shift, n_steps=n_steps,
                 precision=precision)
    return RunSpec(label, columns, train)


TRAY = "image + proprioception, tray camera"
_ROWS = [  # each ingredient on top of the row before it; the last two are the controls' pairs
    _spec("image", False, "linear", "wide", 0),
    _spec("image, hidden-layer head", False, "mlp", "wide", 0),
    _spec("image + proprioception", True, "mlp", "wide", 0),
    _spec(TRAY, True, "mlp", "tray", 0),
    _spec(f"{TRAY}, shift 4", True, "mlp", "tray", 4),
    _spec(f"{TRAY}, shift 4, 3-step returns", True, "mlp", "tray", 4, n_steps=3),
    _spec(f"{TRAY}, float32", True, "mlp", "tray", 0, precision="float32"),
]


def _rows(profile: str) -> list[RunSpec]:
    return list(_ROWS)


def row_training(label: str) -> dict:
    """The training fields of the row `label` (what another study trains as that recipe)."""
    return dict(next(spec for spec in _ROWS if spec.label == label).train)


QUICK_FRAMES = 40_000  # about 15 minutes a run two at a time on this 2-core machine (bfloat16)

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
        Finding("tray camera", TRAY, "image + proprioception"),
        Finding("random shift", f"{TRAY}, shift 4", TRAY),
        Finding("3-step returns", f"{TRAY}, shift 4, 3-step returns", f"{TRAY}, shift 4"),
        Finding("bfloat16 encoder, success", TRAY, f"{TRAY}, float32")),
        # its speed is measured side by side (`benchmarks/train_profile.py --precisions`), not
        # from these runs, which train at whatever load the machine has at the time
        lambda groups: "bfloat16's speed: `results/speed/precision/` (measured side by side)."),
    columns=(ROW, ("observation", column("observation")), ("head", column("head")),
             ("camera", column("camera")),
             ("shift (px)", column("shift")), ("n-step", column("n_steps")),
             ("precision", column("precision")), SUCCESS,
             STEPS, TRAIN_MIN, FRAMES_PER_S, FRAMES_TO, SEEDS))
