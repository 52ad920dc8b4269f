"""`headline`: the best learner of the state and of the pixel setting against the paper's
headline (92.37% grasp success at about 32 steps a task).

Each learner trains on the cube and on the training objects; every run is evaluated on the
cube, the training objects and the held-out test objects (200 episodes each under `quick`),
so the README's headline is regenerated at the current commit by one command. The state
learner is VDN, the learner of the earlier headline (`results/headline/`, trained with older
code); the pixel learner is dqn with a row of the pixel recipe (`PIXEL_ROW`: the image alone,
from the tray camera and the wrist camera, random shift, 3-step returns).
"""
from __future__ import annotations

from functools import partial

from marl_arm.bench.plots import CONVERGED_LINE, learning_curves, table_chart
from marl_arm.bench.studies._shared import SMOKE_PIXELS, STATE, TASK
from marl_arm.bench.studies.pixel_recipe import WRIST_IMAGE_ONLY, row_training
from marl_arm.bench.study import Budget, RunSpec, Study
from marl_arm.bench.tables import (
    ROW,
    SEEDS,
    STEPS,
    SUCCESS,
    TRAIN_MIN,
    RowGroup,
    column,
    evaluated_on,
    evaluation_success,
    learned,
)

PAPER_SUCCESS, PAPER_STEPS = 0.9237, 32
TARGETS = (*CONVERGED_LINE, (PAPER_SUCCESS, f"the paper's {PAPER_SUCCESS:.2%}"))
EVALUATIONS = (("cube", {"object_set": "cube"}), ("training objects", {"object_set": "train"}),
               ("test objects", {"object_set": "test"}))
STATE_LEARNER = "vdn"
# The pixel recipe's row the headline trains: with the wrist camera's view beside the tray
# camera's, dqn on the training objects ended at 0.815 and 0.835 with the proprioception (seeds 0
# and 1, 40,000 frames) against the tray camera's 0.765 and 0.75, and at 0.835 from the images
# alone (seed 0), the setting the paper's policy sees (decisions.md); the ablation's verdicts are
# to confirm it.
PIXEL_ROW = WRIST_IMAGE_ONLY
PIXEL_OBSERVATION = "image, tray and wrist cameras"
PIXELS = row_training(PIXEL_ROW)
PIXEL_LEARNER = PIXELS.pop("algo")
_OBJECT_SETS = (("cube", "cube"), ("training objects", "train"))
# frames per run: profile -> setting -> object set. The pixel learner trains on the training
# objects for the 100,000 frames the pixel issue allows: the tray camera's was still rising at
# 40,000 (0.77 held out) and ended at 0.80-0.85 at 100,000 (decisions.md).
_FRAMES = {"smoke": {"state": {"cube": 200, "train": 200}, "pixels": {"cube": 200, "train": 200}},
           "quick": {"state": {"cube": 40_000, "train": 60_000},
                     "pixels": {"cube": 40_000, "train": 100_000}},
           "paper": {"state": {"cube": 100_000, "train": 100_000},
                     "pixels": {"cube": 100_000, "train": 100_000}}}


def _rows(profile: str) -> list[RunSpec]:
    rows = []
    for setting, algo, observation, fields in (
            ("state", STATE_LEARNER, "state", STATE),
            ("pixels", PIXEL_LEARNER, PIXEL_OBSERVATION, PIXELS)):
        # smoke: the cube rows only (the tests' time; every run is still evaluated on all sets)
        for trained_on, object_set in _OBJECT_SETS[:1] if profile == "smoke" else _OBJECT_SETS:
            frames = _FRAMES[profile][setting][object_set]
            rows.append(RunSpec(
                f"{algo}, {observation}, {trained_on}",
                {"algo": algo, "observation": observation, "trained_on": object_set,
                 "frames": frames},  # the object set's name, as the baseline rows give it
                dict(algo=algo, **fields, object_set=object_set, frames=frames,
                     eval_every=frames if profile == "smoke" else frames // 4,
                     buffer_size=frames)))
    return rows


def paper_note(groups: list[RowGroup]) -> str:
    """Against the paper, per learned row and object set: whether the success IQM's whole 95%
    interval is above 92.37% ("beats it"), only its point estimate ("point estimate only") or
    neither ("below"), and the row's steps per success on its training objects."""
    lines = []
    for group in (g for g in groups if g.kind == "learned"):
        verdicts = [f"{name} {_against_paper(evaluation_success(group, name))}"
                    for name, _ in EVALUATIONS]
        steps = learned("mean_success_steps")(group)
        lines.append(f"{group.label}: {'; '.join(verdicts)}; {steps} steps per success")
    return (f"Against the paper's {PAPER_SUCCESS:.2%} at about {PAPER_STEPS} steps: "
            + ". ".join(lines) + ".")


def _against_paper(success: tuple | None) -> str:
    if success is None:
        return "not evaluated"
    rate, low, _ = success
    if low > PAPER_SUCCESS:
        return "beats it"
    return "point estimate only" if rate > PAPER_SUCCESS else "below"


_BUDGETS = {
    "smoke": Budget(seeds=1, final_episodes=2, baseline_episodes=3, train=SMOKE_PIXELS),
    "quick": Budget(seeds=5, final_episodes=200, baseline_episodes=200,
                    train=dict(TASK, eval_episodes=20)),
    "paper": Budget(seeds=5, final_episodes=200, baseline_episodes=200,
                    train=dict(TASK, eval_episodes=50)),
}

STUDY = Study(
    name="headline", title="The headline: the best learners against the paper's 92.37%",
    tuned=True, budgets=_BUDGETS, rows=_rows, evaluations=EVALUATIONS,
    baseline_columns={"object_set": "trained_on"}, notes=(paper_note,),
    plots=(("learning_curves.png", partial(learning_curves, targets=TARGETS)),
           ("success.png", partial(table_chart, targets=TARGETS))),
    columns=(ROW, ("learner", column("algo")), ("observation", column("observation")),
             ("trained on", column("trained_on")), ("frames", column("frames")),
             ("success on its training objects", SUCCESS[1]),
             *((f"success, {name}", evaluated_on(name)) for name, _ in EVALUATIONS),
             STEPS, TRAIN_MIN, SEEDS))
