"""The RGB-D image (`rgbd=True`): the camera's depth as a fourth channel, what it measures, and
the learners that read it."""
from __future__ import annotations

import numpy as np
import pytest
import torch
from torch import nn

from marl_arm.envs.arm_grasp import ArmGraspEnv
from marl_arm.models import make_encoder
from marl_arm.models.encoders import IMAGE_ENCODERS
from marl_arm.sim.camera import DEPTH_RANGE_M, FAR_M, NEAR_M, depth_levels
from marl_arm.trainers import Trainer
from marl_arm.trainers.checkpoint import load_checkpoint
from reference.cases import TINY, tiny_config


def _z_buffer(distance_m):
    """The OpenGL depth-buffer value of a point `distance_m` along the camera's axis."""
    distance_m = np.asarray(distance_m, dtype=np.float64)
    return (FAR_M - FAR_M * NEAR_M / distance_m) / (FAR_M - NEAR_M)


def test_depth_levels_are_linear_in_distance_over_the_range_and_clip_outside():
    low, high = DEPTH_RANGE_M
    distances = np.array([NEAR_M, low, low + 0.2 * (high - low), low + 0.6 * (high - low), high,
                          FAR_M])
    assert depth_levels(_z_buffer(distances)).tolist() == [0, 0, 51, 153, 255, 255]


@pytest.mark.parametrize("obs_type", ["pixels", "pixels_proprio"])
def test_the_rgbd_image_is_the_rgb_image_and_a_depth_channel(obs_type):
    """Same seed, same episode: the RGB-D observation's first three channels are the RGB
    observation, and the spaces say four channels."""
    envs = {rgbd: ArmGraspEnv(obs_type=obs_type, rgbd=rgbd, camera="tray", object_set="train")
            for rgbd in (False, True)}
    images = {}
    for rgbd, env in envs.items():
        observations, _ = env.reset(seed=7)
        observation = observations["joint_0"]
        assert env.observation_space("joint_0").contains(observation)
        images[rgbd] = observation["pixels"] if obs_type == "pixels_proprio" else observation
    assert images[False].shape == (64, 64, 3) and images[True].shape == (64, 64, 4)
    assert np.array_equal(images[True][..., :3], images[False])
    assert len(np.unique(images[True][..., 3])) > 10  # the channel varies across the scene


def test_the_depth_channel_measures_the_distance_to_the_object():
    """At the pixel where the cube's top centre projects, the channel holds that point's distance
    along the camera's axis, within 3 levels (12 mm) somewhere in the 3x3 pixels around it."""
    env = ArmGraspEnv(obs_type="pixels", rgbd=True, camera="tray", object_set="cube")
    camera = env.scene.camera
    view = np.array(camera._view).reshape(4, 4).T  # pybullet's matrices are column-major
    projection = np.array(camera._projection).reshape(4, 4).T
    low, high = DEPTH_RANGE_M
    for seed in range(5):
        observations, _ = env.reset(seed=seed)
        image = observations["joint_0"]
        lower, upper = env.scene._p.getAABB(env.scene.objects[0])
        top = np.array([(lower[0] + upper[0]) / 2, (lower[1] + upper[1]) / 2, upper[2], 1.0])
        eye = view @ top
        want = (-eye[2] - low) / (high - low) * 255.0
        clip = projection @ eye
        x, y = clip[:2] / clip[3]  # in [-1, 1], y up
        col, row = int((x + 1) / 2 * camera.image_size), int((1 - y) / 2 * camera.image_size)
        window = image[row - 1:row + 2, col - 1:col + 2, 3].astype(float)
        assert np.abs(window - want).min() <= 3, (seed, window, want)


def test_rgbd_is_a_bool():
    with pytest.raises(TypeError, match="rgbd must be a bool"):
        ArmGraspEnv(obs_type="pixels", rgbd="yes")


@pytest.mark.parametrize("model", IMAGE_ENCODERS)
def test_every_image_encoder_reads_four_channels(model):
    encoder = make_encoder(model, (32, 32, 4))
    first = next(m for m in encoder.modules() if isinstance(m, nn.Conv2d))
    assert first.in_channels == 4
    images = torch.randint(0, 256, (2, 32, 32, 4), dtype=torch.uint8)
    assert encoder(images).shape == (2, encoder.features)


def test_a_pixel_learner_trains_on_the_rgbd_image_with_the_shift(tmp_path):
    config = tiny_config({**TINY, "algo": "dqn", "obs_type": "pixels_proprio", "rgbd": True,
                          "model": "cnn", "image_size": 32, "augment_pad": 2, "frames": 400},
                         str(tmp_path / "run"))
    Trainer(config).run()
    weights = load_checkpoint(config.out)["modules"]["loss"]
    first = next(v for k, v in weights.items() if k.endswith("weight") and v.dim() == 4)
    assert first.shape[1] == 4 and torch.isfinite(first).all()
