"""Filmstrips of one episode: the images a controller saw, split per camera, for the scripted
controller (`marl-arm demo`) and a trained run (`marl-arm eval RUN --filmstrip PNG`)."""
from __future__ import annotations

import json
import os

import matplotlib.image
import numpy as np
import pytest

from baselines import ScriptedIKPolicy
from marl_arm.cli import main as cli_main
from marl_arm.envs.arm_grasp import ArmGraspEnv
from marl_arm.envs.config import ArmGraspConfig
from marl_arm.filmstrip import camera_views, film_episode, record_episode, save_filmstrip


@pytest.mark.parametrize("rgbd, wrist, names", [
    (False, False, ["camera"]), (True, False, ["camera", "depth"]),
    (False, True, ["camera", "wrist camera"]), (True, True, ["camera", "depth", "wrist camera"])])
def test_an_observed_image_splits_into_its_cameras_views(rgbd, wrist, names):
    config = ArmGraspConfig(obs_type="pixels", image_size=16, rgbd=rgbd, wrist_camera=wrist)
    image = np.arange(16 * 16 * config.image_channels, dtype=np.int64).reshape(
        16, 16, config.image_channels) % 256
    views = camera_views(image, config)
    assert [name for name, _ in views] == names
    assert np.array_equal(views[0][1], image[..., :3])
    if rgbd:
        assert np.array_equal(dict(views)["depth"], image[..., 3])
    if wrist:
        assert np.array_equal(dict(views)["wrist camera"], image[..., -3:])
    state = ArmGraspConfig(obs_type="state")
    assert [name for name, _ in camera_views(image[..., :3], state)] == ["render"]


def test_a_recorded_episode_holds_every_observed_image_in_order(tmp_path):
    """The scripted controller's episode: the reset's image, then one per step, each the
    observation the env gave; the PNG has a row per camera."""
    env = ArmGraspEnv(obs_type="pixels", image_size=32, wrist_camera=True, max_cycles=20)
    fresh = ArmGraspEnv(obs_type="pixels", image_size=32, wrist_camera=True, max_cycles=20)
    try:
        frames, info = record_episode(env, ScriptedIKPolicy(), seed=3)
        first, _ = fresh.reset(seed=3)
    finally:
        env.close(), fresh.close()
    assert np.array_equal(frames[0], first["joint_0"])
    assert all(frame.shape == (32, 32, 6) for frame in frames)
    assert 2 <= len(frames) <= 21 and "is_success" in info
    one_row = save_filmstrip(frames, ArmGraspConfig(obs_type="pixels", image_size=32),
                             str(tmp_path / "one.png"), "one camera")
    two_rows = save_filmstrip(frames, env.config, str(tmp_path / "two.png"), "two cameras")
    height = [matplotlib.image.imread(path).shape[0] for path in (one_row, two_rows)]
    assert height[1] > 1.5 * height[0]


def test_eval_films_the_trained_policy_on_the_episode_it_scored(tmp_path, capsys):
    """`marl-arm eval RUN --filmstrip PNG` films the first evaluated episode: as many steps as
    the evaluation counted for it, and the outcome it scored."""
    out = str(tmp_path / "run")
    cli_main(["train", "--algo", "dqn", "--obs-type", "pixels", "--wrist-camera", "--model",
              "cnn", "--image-size", "32", "--frames", "200", "--frames-per-batch", "100",
              "--eval-every", "200", "--eval-episodes", "1", "--max-cycles", "8",
              "--batch-size", "8", "--buffer-size", "200", "--out", out])
    capsys.readouterr()
    png = str(tmp_path / "film.png")
    cli_main(["eval", out, "--episodes", "1", "--filmstrip", png])
    printed = capsys.readouterr().out
    assert f"saved {png}" in printed and os.path.getsize(png) > 0
    with open(os.path.join(out, "final_eval.json")) as stream:
        evaluated = json.load(stream)
    steps, lifted = evaluated["episode_steps"][0], evaluated["episode_successes"][0]
    frames, title, _ = film_episode(out)
    assert len(frames) == steps + 1
    assert ("lifted" if lifted else "missed") in title
    assert f"in {steps} steps" in title and "seed 1000000" in title


def test_a_state_env_without_rgb_rendering_or_a_film_of_no_columns_is_refused(tmp_path):
    env = ArmGraspEnv(obs_type="state", max_cycles=5)
    try:
        with pytest.raises(ValueError, match="render_mode='rgb_array'"):
            record_episode(env, ScriptedIKPolicy(), seed=0)
    finally:
        env.close()
    with pytest.raises(ValueError, match="columns must be at least 1, got 0"):
        save_filmstrip([np.zeros((8, 8, 3), np.uint8)], ArmGraspConfig(obs_type="pixels"),
                       str(tmp_path / "none.png"), "nothing", columns=0)
