"""Filmstrips: one seeded episode as rows of the images a controller saw, one row per camera.

`marl-arm demo` films the scripted controller; `marl-arm eval RUN --filmstrip PNG` films a
trained policy on one of its held-out episodes, at the resolution it learnt from, so that one can
check what the image shows at the moment of the grasp. An image observation is split into its
views (`camera_views`): the fixed camera's RGB, its depth under `rgbd` (grey levels), and the
wrist camera's RGB under `wrist_camera`. A state observation has no image; its film is the env's
`render()`.
"""
from __future__ import annotations

import os

import numpy as np

from marl_arm.envs.arm_grasp import ArmGraspEnv
from marl_arm.envs.config import ArmGraspConfig

FRAMES = 10  # columns of a filmstrip: evenly spaced steps, the first and the last among them


def record_episode(env: ArmGraspEnv, policy, seed: int) -> tuple[list[np.ndarray], dict]:
    """The images `policy` (`act(env, observations)`) saw in the episode seeded `seed`: the
    reset's, then one after each step, each (H, W, C) uint8; and the last step's info. A state
    env is filmed through `render()`, so it needs `render_mode="rgb_array"`."""
    if not env.config.sees_image and env.render_mode != "rgb_array":
        raise ValueError("a state env is filmed through render(): create it with "
                         "render_mode='rgb_array'")
    observations, _ = env.reset(seed=seed)
    frames, info = [_seen(env, observations)], {}
    while env.agents:
        observations, _, _, _, infos = env.step(policy.act(env, observations))
        frames.append(_seen(env, observations))
        info = infos[env.possible_agents[0]]
    return frames, info


def _seen(env: ArmGraspEnv, observations: dict) -> np.ndarray:
    if not env.config.sees_image:
        return env.render()
    observation = observations[env.possible_agents[0]]
    return observation["pixels"] if isinstance(observation, dict) else observation


def camera_views(image: np.ndarray, config: ArmGraspConfig) -> list[tuple[str, np.ndarray]]:
    """(name, view) per camera of an observed `image` (H, W, image_channels): "camera" (H, W,
    3), "depth" (H, W) under `rgbd`, "wrist camera" (H, W, 3) under `wrist_camera`; a state
    env's render is one "render" view."""
    if not config.sees_image:
        return [("render", image)]
    views, at = [("camera", image[..., :3])], 3
    if config.rgbd:
        views.append(("depth", image[..., 3]))
        at = 4
    if config.wrist_camera:
        views.append(("wrist camera", image[..., at:at + 3]))
    return views


def save_filmstrip(frames: list[np.ndarray], config: ArmGraspConfig, path: str, title: str,
                   columns: int = FRAMES) -> str:
    """Draw up to `columns` evenly spaced `frames` (one column each, one row per camera view)
    under `title`; save the PNG at `path` and return it."""
    if columns < 1:
        raise ValueError(f"columns must be at least 1, got {columns}")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    picks = np.linspace(0, len(frames) - 1, min(columns, len(frames))).round().astype(int)
    names = [name for name, _ in camera_views(frames[0], config)]
    figure, axes = plt.subplots(len(names), len(picks), squeeze=False,
                                figsize=(1.5 * len(picks), 1.5 * len(names) + 0.6))
    figure.subplots_adjust(wspace=0.05, hspace=0.08)
    for column, step in enumerate(picks):
        for row, (name, view) in enumerate(camera_views(frames[step], config)):
            axis = axes[row, column]
            axis.imshow(view, cmap="gray" if view.ndim == 2 else None, vmin=0, vmax=255)
            axis.set_xticks([]), axis.set_yticks([])
            if row == 0:
                axis.set_title(f"step {step}", fontsize=9)
            if column == 0:
                axis.set_ylabel(name, fontsize=9)
    figure.suptitle(title, fontsize=10)
    os.makedirs(os.path.dirname(path) or ".", exist_ok=True)
    figure.savefig(path, dpi=100, bbox_inches="tight")
    plt.close(figure)
    return path


def outcome(info: dict, steps: int) -> str:
    """"lifted (0.21 m) in 9 steps" or "missed (0.00 m) in 50 steps"."""
    return (f"{'lifted' if info.get('is_success') else 'missed'} "
            f"({info.get('lift_height', 0.0):.2f} m) in {steps} steps")


def film_episode(run_dir: str, seed: int | None = None, trained: tuple | None = None
                 ) -> tuple[list[np.ndarray], str, ArmGraspConfig]:
    """The images the trained policy of `run_dir` (a run directory or its checkpoint) saw on the
    episode seeded `seed` (default: its first held-out evaluation episode), a title saying the
    run, the seed and the outcome, and the env's configuration. `trained`: the run's (config,
    agent) where the caller has loaded them already (`load_trained`)."""
    from marl_arm.trainers.faces import LearnedPolicy
    from marl_arm.trainers.trainer import load_trained

    config, agent = trained or load_trained(run_dir)
    seed = config.eval_seed if seed is None else int(seed)
    env_options = vars(config.env)
    if not config.env.sees_image:  # a state policy's film is the env's render
        env_options = {**env_options, "render_mode": "rgb_array"}
    env = ArmGraspEnv(**env_options)
    try:
        frames, info = record_episode(env, LearnedPolicy(agent.policy, agent.keys, config.face),
                                      seed)
    finally:
        env.close()
    run_name = os.path.basename(os.path.normpath(
        os.path.dirname(run_dir) if os.path.isfile(run_dir) else run_dir))
    title = f"{config.algo} ({run_name}), seed {seed}: {outcome(info, len(frames) - 1)}"
    return frames, title, config.env


def film_run(run_dir: str, path: str, seed: int | None = None,
             trained: tuple | None = None) -> str:
    """Save `film_episode(run_dir, seed, trained)` as a filmstrip at `path`; returns the path."""
    frames, title, env_config = film_episode(run_dir, seed, trained)
    return save_filmstrip(frames, env_config, path, title)
