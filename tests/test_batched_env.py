"""`ArmGraspBatchEnv` steps several envs as one TorchRL env, equal to the face's wrapper."""
import dataclasses

import pytest
import torch
from torchrl.envs.utils import check_env_specs

from marl_arm.trainers import TrainConfig
from marl_arm.trainers.batched_env import ArmGraspBatchEnv
from marl_arm.trainers.config import TRAINING_ENV
from marl_arm.trainers.faces import make_env
from marl_arm.trainers.trainer import collector_env_seeds

STEPS = 120  # enough for every env of the batch to end episodes at different steps

CASES = {
    "single-state": ("single", {}),
    "joint-state": ("joint", {}),
    "vector-continuous": ("vector", {"continuous": True}),
    "single-pixels": ("single", {"obs_type": "pixels", "image_size": 24}),
    "joint-pixels": ("joint", {"obs_type": "pixels", "image_size": 24}),
    "single-pixels-proprio": ("single", {"obs_type": "pixels_proprio", "image_size": 24}),
    "joint-pixels-proprio": ("joint", {"obs_type": "pixels_proprio", "image_size": 24}),
}


@pytest.mark.parametrize("case", CASES)
def test_batch_equals_one_wrapper_per_env(case):
    """Env i of the batch gives, step for step and across its own resets, what the face's
    TorchRL wrapper seeded alike gives for the same actions."""
    face, changes = CASES[case]
    config = dataclasses.replace(TRAINING_ENV, **changes)
    check_env_specs(ArmGraspBatchEnv(face, config, [1, 2]))
    seeds = [5, 6]
    torch.manual_seed(0)
    batch = ArmGraspBatchEnv(face, config, seeds).rollout(STEPS, break_when_any_done=False)
    done_steps = batch["next", "done"].squeeze(-1).nonzero()[:, 1].tolist()
    assert len(set(done_steps)) > 1, "the envs should end episodes at different steps"
    for i, seed in enumerate(seeds):
        wrapper = make_env(face, config, seed)
        td, steps = wrapper.reset(), []
        for t in range(STEPS):
            td.set(wrapper.action_key, batch[i, t].get(wrapper.action_key))
            td, td_next = wrapper.step_and_maybe_reset(td)
            steps.append(td)
            td = td_next
        expected = torch.stack(steps).exclude(("joint", "info"), ("next", "joint", "info"))
        assert set(expected.keys(True, True)) == set(batch[i].keys(True, True))
        for key in expected.keys(True, True):
            assert torch.equal(expected.get(key), batch[i].get(key)), (case, i, key)


def test_set_seed_reseeds_every_env():
    env = ArmGraspBatchEnv("single", TRAINING_ENV, [0, 1])
    env.set_seed(7)
    first = env.reset()["observation"]
    again = ArmGraspBatchEnv("single", TRAINING_ENV, [7, 8]).reset()["observation"]
    assert torch.equal(first, again)
    assert not torch.equal(first[0], first[1])


def test_collector_env_seeds_are_disjoint_across_workers_and_segments():
    config = TrainConfig.from_options(algo="dqn", workers=2, num_envs=4, frames=4000,
                                      eval_every=1000, seed=3)
    seeds = [s for segment in range(4) for worker in range(2)
             for s in collector_env_seeds(config, segment, worker)]
    assert len(set(seeds)) == len(seeds) == 32
    assert min(seeds) == 3000 and max(seeds) < 4000


def test_frames_per_batch_must_divide_among_envs():
    with pytest.raises(ValueError, match=r"frames_per_batch \(200\) must be a multiple of "
                                         r"workers x num_envs \(1 x 3\)"):
        TrainConfig.from_options(algo="dqn", num_envs=3)
    with pytest.raises(ValueError, match="num_envs"):
        TrainConfig.from_options(algo="dqn", num_envs=0)


def test_seeds_must_be_given():
    with pytest.raises(ValueError, match="seeds must hold at least one seed"):
        ArmGraspBatchEnv("single", TRAINING_ENV, [])


def test_reseeded_env_repeats_a_fresh_one():
    """The trainer reuses its envs across checkpoint segments: after any history, reseeding
    gives the episodes of a fresh env (on the training objects too, whose bodies are reloaded)."""
    config = dataclasses.replace(TRAINING_ENV, object_set="train", num_objects=3)
    used = ArmGraspBatchEnv("single", config, [3, 4])
    used.rollout(150, break_when_any_done=False)
    used.reseed([11, 12])
    torch.manual_seed(2)
    after_history = used.rollout(100, break_when_any_done=False)
    torch.manual_seed(2)
    fresh = ArmGraspBatchEnv("single", config, [11, 12]).rollout(100, break_when_any_done=False)
    assert after_history["next", "done"].any()
    for key in fresh.keys(True, True):
        assert torch.equal(after_history.get(key), fresh.get(key)), key
    with pytest.raises(ValueError, match=r"seeds must hold one seed per env \(2\), got 1"):
        used.reseed([1])
