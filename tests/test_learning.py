"""Learning, end to end: on the easy setting (the cube, 3 joints) a short seeded DQN run beats the
random controller on the same held-out episodes by a clear margin, from the state vector and from
the camera image alone (that one, about a minute, runs with `-m slow`)."""
from __future__ import annotations

import pytest

from baselines import POLICIES, evaluate_policy
from marl_arm.envs.arm_grasp import ArmGraspEnv
from marl_arm.evaluation import wilson_interval
from marl_arm.trainers import TrainConfig, Trainer

EPISODES = 30


def test_a_short_dqn_run_beats_the_random_controller(tmp_path):
    config = TrainConfig.from_options(algo="dqn", frames=3000, lr=1e-3, eval_every=3000,
                                      eval_episodes=EPISODES, out=str(tmp_path / "dqn"))
    learned = Trainer(config).run()
    seeds = range(config.eval_seed, config.eval_seed + EPISODES)
    random = evaluate_policy(POLICIES["random"](), ArmGraspEnv(**vars(config.env)), seeds)
    assert learned["first_seed"] == seeds[0] and learned["episodes"] == EPISODES
    low, _ = wilson_interval(sum(learned["episode_successes"]), EPISODES)
    assert learned["success_rate"] >= random.success_rate + 0.2
    assert low > random.success_rate


@pytest.mark.slow
def test_a_short_dqn_run_from_pixels_beats_the_random_controller(tmp_path):
    """The small CNN on a 32x32 image, 4,000 frames (about 45 s on 2 idle cores): 0.50 where
    random succeeds in about 0.05 of episodes when this was written."""
    config = TrainConfig.from_options(algo="dqn", frames=4000, lr=1e-3, eval_every=4000,
                                      eval_episodes=EPISODES, obs_type="pixels", model="cnn",
                                      image_size=32, buffer_size=4000,
                                      out=str(tmp_path / "dqn-pixels"))
    learned = Trainer(config).run()
    seeds = range(config.eval_seed, config.eval_seed + EPISODES)
    random = evaluate_policy(POLICIES["random"](), ArmGraspEnv(**vars(config.env)), seeds)
    low, _ = wilson_interval(sum(learned["episode_successes"]), EPISODES)
    assert learned["success_rate"] >= random.success_rate + 0.25
    assert low > random.success_rate
