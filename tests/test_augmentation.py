"""Random-shift augmentation (`marl_arm.trainers.augmentation`), checked against explicit
padding and slicing, and wired into both families' minibatches."""
from __future__ import annotations

import numpy as np
import pytest
import torch
from tensordict import TensorDict

from marl_arm.trainers import TrainConfig, Trainer
from marl_arm.trainers.augmentation import random_shift, shift, shift_observations

PAD = 3


def _images(*leading, size=12, seed=0) -> torch.Tensor:
    """Random uint8 images (*leading, size, size, 3): no two crops of one are alike."""
    generator = torch.Generator().manual_seed(seed)
    return torch.randint(0, 256, (*leading, size, size, 3), dtype=torch.uint8,
                         generator=generator)


def _crop(image: torch.Tensor, dy: int, dx: int, pad: int) -> torch.Tensor:
    """The crop at (dy, dx) of `image` (H, W, C) padded by `pad` edge pixels (numpy's own)."""
    padded = np.pad(image.numpy(), ((pad, pad), (pad, pad), (0, 0)), mode="edge")
    height, width = image.shape[:2]
    return torch.from_numpy(padded[dy:dy + height, dx:dx + width])


def _offsets_of(shifted: torch.Tensor, image: torch.Tensor, pad: int) -> list[tuple]:
    """Every offset in [0, 2 * pad]^2 whose crop of `image` equals `shifted`."""
    return [(dy, dx) for dy in range(2 * pad + 1) for dx in range(2 * pad + 1)
            if torch.equal(_crop(image, dy, dx, pad), shifted)]


def test_every_offset_is_the_slice_of_the_padded_image():
    image = _images(size=9)
    for dy in range(2 * PAD + 1):
        for dx in range(2 * PAD + 1):
            got = shift(image[None], torch.tensor([[dy, dx]]), PAD)[0]
            assert torch.equal(got, _crop(image, dy, dx, PAD)), (dy, dx)


def test_each_sample_is_shifted_within_the_pad_by_an_offset_of_its_own():
    images = _images(64)
    torch.manual_seed(0)
    shifted = random_shift(images, PAD)
    assert shifted.dtype == torch.uint8 and shifted.shape == images.shape
    offsets = []
    for k in range(len(images)):
        found = _offsets_of(shifted[k], images[k], PAD)
        assert len(found) == 1, (k, found)  # within the pad, and only one crop fits
        offsets += found
    assert len(set(offsets)) > 20  # 49 possible offsets, drawn per sample


@pytest.mark.parametrize("pad", [0, 1, 4])
def test_no_pad_and_the_centre_offset_are_the_identity(pad):
    images = _images(5)
    assert torch.equal(random_shift(images, 0), images)
    centre = torch.full((5, 2), pad)
    assert torch.equal(shift(images, centre, pad), images)


def test_the_same_seed_gives_the_same_shifts_and_another_seed_others():
    images = _images(32)
    outputs = []
    for seed in (0, 0, 1):
        torch.manual_seed(seed)
        outputs.append(random_shift(images, PAD))
    assert torch.equal(outputs[0], outputs[1])
    assert not torch.equal(outputs[0], outputs[2])
    generator = torch.Generator().manual_seed(0)
    assert torch.equal(random_shift(images, PAD, generator=generator), outputs[0])


def test_agents_share_their_samples_shift_or_draw_their_own():
    """(batch, agents, H, W, C): with one independent dimension every agent's copy of the
    camera image gets its sample's shift; with both, every agent its own."""
    camera = _images(16)
    images = camera[:, None].expand(16, 3, *camera.shape[1:])
    torch.manual_seed(0)
    shared = random_shift(images, PAD, independent_dims=1)
    assert all(torch.equal(shared[:, k], shared[:, 0]) for k in range(3))
    own = random_shift(images, PAD)
    assert not all(torch.equal(own[:, k], own[:, 0]) for k in range(3))
    for sample in range(16):
        for agent in range(3):
            for result in (shared, own):
                assert len(_offsets_of(result[sample, agent], camera[sample], PAD)) == 1


def test_observation_and_next_observation_are_shifted_independently():
    """The same images as observation and next observation come out shifted by different
    offsets, and the tensors the minibatch was sampled from are left as they were."""
    images = _images(32)
    stored = images.clone()
    minibatch = TensorDict({"pixels": images, "next": {"pixels": images}}, batch_size=[32])
    torch.manual_seed(0)
    shift_observations(minibatch, "pixels", PAD)
    now, following = minibatch.get("pixels"), minibatch.get(("next", "pixels"))
    assert torch.equal(images, stored)
    pairs = [(_offsets_of(now[k], images[k], PAD), _offsets_of(following[k], images[k], PAD))
             for k in range(32)]
    assert all(len(a) == 1 and len(b) == 1 for a, b in pairs)
    assert sum(a != b for a, b in pairs) > 25


def test_a_joint_minibatch_shifts_each_samples_shared_image_alike():
    camera = _images(8)
    images = camera[:, None].expand(8, 3, *camera.shape[1:]).clone()
    minibatch = TensorDict({"joint": {"observation": images},
                            "next": {"joint": {"observation": images.clone()}}},
                           batch_size=[8])
    torch.manual_seed(0)
    shift_observations(minibatch, ("joint", "observation"), PAD, shared_image=True)
    for key in (("joint", "observation"), ("next", "joint", "observation")):
        shifted = minibatch.get(key)
        assert all(torch.equal(shifted[:, k], shifted[:, 0]) for k in range(3))
        assert not torch.equal(shifted, images)


def test_bad_pads_and_offsets_are_refused():
    with pytest.raises(ValueError, match="pad"):
        random_shift(_images(2), -1)
    with pytest.raises(ValueError, match="offsets"):
        shift(_images(2), torch.full((2, 2), 2 * PAD + 1), PAD)


@pytest.mark.parametrize("changes,match", [
    (dict(augment_pad=4), "augment_pad shifts images: it needs obs_type 'pixels'"),
    (dict(algo="ppo", augment_pad=2), "augment_pad shifts images"),
    (dict(obs_type="pixels", model="cnn", augment_pad=-1), "augment_pad must be"),
])
def test_augmentation_of_a_state_observation_is_refused(changes, match):
    with pytest.raises(ValueError, match=match):
        TrainConfig.from_options(**changes)


TINY_PIXELS = dict(frames=200, frames_per_batch=100, eval_every=200, eval_episodes=1,
                   batch_size=16, max_cycles=10, obs_type="pixels", model="cnn",
                   image_size=24)


@pytest.mark.parametrize("algo,options", [
    ("dqn", dict(updates_per_batch=2, buffer_size=500)),
    ("iql", dict(updates_per_batch=2, buffer_size=500)),
    ("ppo", dict(ppo_epochs=1)),
])
def test_each_family_learns_from_shifted_minibatches(tmp_path, monkeypatch, algo, options):
    """With augment_pad the loss sees shifted images (observation and next observation)
    where it saw the collected ones, and the seeded run learns other weights."""
    import marl_arm.trainers.algorithms.clipped_ppo as clipped_ppo
    import marl_arm.trainers.algorithms.q_learning as q_learning

    calls = []
    module = clipped_ppo if algo == "ppo" else q_learning

    def counted(minibatch, key, pad, shared_image=False):
        calls.append((pad, shared_image))
        return shift_observations(minibatch, key, pad, shared_image)

    monkeypatch.setattr(module, "shift_observations", counted)
    weights = {}
    for pad in (0, 2):
        config = TrainConfig.from_options(algo=algo, **TINY_PIXELS, **options, augment_pad=pad,
                                          out=str(tmp_path / f"pad{pad}"))
        trainer = Trainer(config)
        trainer.run()
        weights[pad] = torch.cat([p.detach().flatten()
                                  for p in trainer.agent.loss.parameters()])
    assert calls and {c for c in calls if c[0]} == {(2, algo == "iql")}
    assert not torch.equal(weights[0], weights[2])


@pytest.mark.parametrize("algo,changes", [("ppo", {}), ("ippo", {}),
                                          ("ppo", {"continuous": True})])
def test_ppo_on_shifted_images_starts_each_batch_at_a_ratio_of_one(tmp_path, algo, changes):
    """The ratio's old policy sees the same shifted images as the new one: before a step the
    loss's ratio is exactly 1 (the collected log-probabilities, of the unshifted images, would
    not give it), and on the collected images the old policy's log-probabilities are the
    collected ones."""
    from marl_arm.trainers.batched_env import ArmGraspBatchEnv
    from marl_arm.trainers.trainer import build_agent

    config = TrainConfig.from_options(algo=algo, **{**TINY_PIXELS, **changes}, augment_pad=4,
                                      out=str(tmp_path))
    torch.manual_seed(0)
    agent = build_agent(config)
    with torch.no_grad():  # a sharper policy than at initialisation, as training makes it
        for layer in agent.policy.modules():
            if isinstance(layer, torch.nn.Linear):
                layer.weight.mul_(30.0)
    env = ArmGraspBatchEnv(config.face, config.env, [0, 1], with_state=True)
    with torch.no_grad():  # as the collector acts
        rollout = env.rollout(8, agent.collector_policy, break_when_any_done=False)
    data = agent.process_batch(rollout).reshape(-1)
    env.close()
    old = agent.loss.actor_network_params.detach().clone()
    collected = data[agent.loss.tensor_keys.sample_log_prob]
    torch.testing.assert_close(agent._log_prob(data, old), collected, rtol=1e-4, atol=1e-4)
    shifted = shift_observations(data, agent.keys.observation, 4,
                                 shared_image=agent.face == "joint")
    stale = agent.loss(shifted.clone())["kl_approx"]
    shifted.set(agent.loss.tensor_keys.sample_log_prob, agent._log_prob(shifted, old))
    assert float(agent.loss(shifted)["kl_approx"]) == 0.0
    assert abs(float(stale)) > 1e-4
