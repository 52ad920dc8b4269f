"""What several studies share: the task's env keywords, the smoke budget, the state budgets and
the scheme (face) of each algorithm as the tables name it."""
from __future__ import annotations

from marl_arm.bench.study import Budget

NUM_ACTIONS = 3  # actions_per_joint in every study: the paper's three choices per joint
# The grasp task every study trains on; learner and env fields stay side by side in one dict.
TASK = dict(object_set="cube", num_joints=3, actions_per_joint=NUM_ACTIONS, max_cycles=50,
            reward_mode="shaped", shaping_scale=5.0)
STATE = dict(obs_type="state", model="mlp")
SMOKE = dict(TASK, frames=200, frames_per_batch=100, eval_every=200, eval_episodes=2,
             batch_size=16, updates_per_batch=1, ppo_epochs=1, max_cycles=10, buffer_size=1000)
# The smoke budget of a study on the camera image: a 32x32 image and tiny minibatches.
SMOKE_PIXELS = {**SMOKE, "image_size": 32, "batch_size": 4, "eval_episodes": 1}
# The learners of the action-space comparison, in table order.
ACTION_SPACE_ALGOS = ("dqn", "ppo", "iql", "vdn", "qmix", "ippo", "mappo")
# The display label of each face of the env (`ALGORITHMS[algo].face`).
SCHEME_LABELS = {"single": "single", "vector": "vectorized", "joint": "joint-as-agent"}


# Frames per run of every state study under `quick` (sweep, action-space, replay, joints): at
# 15,000 dqn and vdn reached 80% in 3 of 5 seeds (results/speed/learning-check/), short of
# converging; on state dqn passes 0.8 by about 20,000. One budget for all, so that the sweep
# tunes at the budget the tuned studies train, and the joints study's m=3 rows are the
# action-space study's (bench/reuse.py).
STATE_QUICK_FRAMES = 30_000
STATE_PAPER_FRAMES = 300_000
# Evaluations per run under `quick`: "frames to 80%" is the first of them at 80%, so its
# resolution is the budget over this (3,000 frames; at 4 it was 7,600, and nearly every run of
# the sweep converged "at 7,600 or 15,000", which cannot tell two rows apart).
STATE_QUICK_EVALUATIONS = 10


def state_budgets(quick_frames: int, paper_frames: int) -> dict:
    """smoke / quick / paper budgets of a state study with `quick_frames` and `paper_frames`
    per run under quick and paper."""
    return {
        "smoke": Budget(seeds=1, final_episodes=3, baseline_episodes=3, train=dict(SMOKE)),
        "quick": Budget(seeds=5, final_episodes=100, baseline_episodes=100,
                        train=dict(TASK, frames=quick_frames,
                                   eval_every=quick_frames // STATE_QUICK_EVALUATIONS,
                                   eval_episodes=20)),
        "paper": Budget(seeds=10, final_episodes=200, baseline_episodes=200,
                        train=dict(TASK, frames=paper_frames, eval_every=paper_frames // 20,
                                   eval_episodes=50)),
    }


def scheme(algo: str) -> str:
    """The table's name for the face `algo` trains on: single, vectorized or joint-as-agent."""
    from marl_arm.trainers import ALGORITHMS  # here, not at the top: `--help` stays light

    return SCHEME_LABELS[ALGORITHMS[algo].face]


def action_space_name(algo: str, num_joints: int) -> str:
    """The action space `algo` gives the learner, e.g. `Discrete(27)` for dqn on 3 joints."""
    label = scheme(algo)
    if label == "single":
        return f"Discrete({NUM_ACTIONS ** num_joints})"
    if label == "vectorized":
        return f"MultiDiscrete([{NUM_ACTIONS}]*{num_joints})"
    return f"{num_joints} x Discrete({NUM_ACTIONS})"
