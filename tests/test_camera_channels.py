"""The image's extra channels: the fixed camera's depth (`rgbd=True`) and the wrist camera's view
(`wrist_camera=True`), what they show, and the learners that read them."""
from __future__ import annotations

import numpy as np
import pytest
import torch
from torch import nn

from marl_arm.envs.arm_grasp import ArmGraspEnv
from marl_arm.models import make_encoder
from marl_arm.models.encoders import IMAGE_ENCODERS
from marl_arm.sim.assets import CUBE_RGBA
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


@pytest.mark.parametrize("name", ["rgbd", "wrist_camera"])
def test_the_extra_channels_are_asked_for_with_a_bool(name):
    with pytest.raises(TypeError, match=f"{name} must be a bool"):
        ArmGraspEnv(obs_type="pixels", **{name: "yes"})


@pytest.mark.parametrize("rgbd", [False, True])
def test_the_wrist_view_follows_the_fixed_cameras_channels(rgbd):
    """Same seed: the first channels are the fixed camera's (and its depth), the last three the
    wrist camera's, which differs from the fixed view."""
    plain = ArmGraspEnv(obs_type="pixels", rgbd=rgbd, camera="tray", object_set="train")
    wrist = ArmGraspEnv(obs_type="pixels", rgbd=rgbd, wrist_camera=True, camera="tray",
                        object_set="train")
    image = plain.reset(seed=3)[0]["joint_0"]
    both = wrist.reset(seed=3)[0]["joint_0"]
    assert wrist.observation_space("joint_0").contains(both)
    assert both.shape == (64, 64, image.shape[-1] + 3)
    assert np.array_equal(both[..., :-3], image)
    assert not np.array_equal(both[..., -3:], image[..., :3])


def _is_cube(pixels: np.ndarray) -> np.ndarray:
    """Which pixels have the cube's hue: red well above green and blue."""
    red, green, blue = (pixels[..., k].astype(int) for k in range(3))
    return (red > 80) & (red > 2 * green) & (red > 2 * blue)


def test_the_wrist_camera_sees_the_object_where_it_lies_below_the_grasp_point():
    """Where the cube's top centre projects through the wrist camera, the cube's pixels are:
    within their bounding box, and within 3 pixels of their centroid (its sides show too) when
    the whole cube is in the image; and the view is centred under the grasp point, so an
    object right below the gripper is in the middle of the image."""
    assert CUBE_RGBA[0] > 2 * max(CUBE_RGBA[1:3])
    env = ArmGraspEnv(obs_type="pixels", wrist_camera=True, camera="tray", object_set="cube")
    camera = env.scene.wrist_camera
    projection = np.array(camera._projection).reshape(4, 4).T
    seen = 0
    for seed in range(10):
        image = env.reset(seed=seed)[0]["joint_0"][..., -3:]
        mask = _is_cube(image)
        rows, cols = np.nonzero(mask)
        edge = camera.image_size - 1
        if mask.sum() < 4 or min(rows.min(), cols.min()) == 0 \
                or max(rows.max(), cols.max()) == edge:
            continue  # the cube lies outside the wrist camera's view, or partly
        lower, upper = env.scene._p.getAABB(env.scene.objects[0])
        top = np.array([(lower[0] + upper[0]) / 2, (lower[1] + upper[1]) / 2, upper[2], 1.0])
        view = np.array(camera.view_matrix(env.scene.arm.grasp_point())).reshape(4, 4).T
        clip = projection @ view @ top
        x, y = clip[:2] / clip[3]
        want = np.array([(1 - y) / 2, (x + 1) / 2]) * camera.image_size  # (row, column)
        assert rows.min() <= want[0] <= rows.max() + 1 and cols.min() <= want[1] <= cols.max() + 1
        assert np.allclose([rows.mean() + 0.5, cols.mean() + 0.5], want, atol=3.0), seed
        seen += 1
        below = env.scene.arm.grasp_point() - (0.0, 0.0, 0.1)
        centre = projection @ view @ np.array([*below, 1.0])
        assert np.allclose(centre[:2] / centre[3], 0.0, atol=1e-6)
    assert seen >= 3


@pytest.mark.parametrize("channels", [4, 7])
@pytest.mark.parametrize("model", IMAGE_ENCODERS)
def test_every_image_encoder_reads_the_images_channels(model, channels):
    encoder = make_encoder(model, (32, 32, channels))
    first = next(m for m in encoder.modules() if isinstance(m, nn.Conv2d))
    assert first.in_channels == channels
    images = torch.randint(0, 256, (2, 32, 32, channels), dtype=torch.uint8)
    assert encoder(images).shape == (2, encoder.features)


def test_a_pixel_learner_trains_on_the_extra_channels_with_the_shift(tmp_path):
    config = tiny_config({**TINY, "algo": "dqn", "obs_type": "pixels_proprio", "rgbd": True,
                          "wrist_camera": True, "model": "cnn", "image_size": 32,
                          "augment_pad": 2, "frames": 400}, str(tmp_path / "run"))
    Trainer(config).run()
    weights = load_checkpoint(config.out)["modules"]["loss"]
    first = next(v for k, v in weights.items() if k.endswith("weight") and v.dim() == 4)
    assert first.shape[1] == 7 and torch.isfinite(first).all()
