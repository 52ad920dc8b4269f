"""Same seed, same episode: within one process and across fresh processes."""
from __future__ import annotations

import hashlib
import subprocess
import sys

import numpy as np
import pytest

from conftest import make_env

EPISODE_SCRIPT = """
import hashlib, sys
import numpy as np
from marl_arm.envs.arm_grasp import ArmGraspEnv
env = ArmGraspEnv(obs_type=sys.argv[1], object_set=sys.argv[2], robot=sys.argv[3], image_size=32)
digest = hashlib.sha256()
rng = np.random.default_rng(7)
for seed in (5, 6):
    observations, _ = env.reset(seed=seed)
    digest.update(observations["joint_0"].tobytes())
    while env.agents:
        observations, *_ = env.step({a: int(rng.integers(3)) for a in env.agents})
        digest.update(observations["joint_0"].tobytes()); digest.update(env.state().tobytes())
print(digest.hexdigest())
"""


def _episode_digest(obs_type: str, object_set: str, robot: str) -> str:
    result = subprocess.run([sys.executable, "-c", EPISODE_SCRIPT, obs_type, object_set, robot],
                            capture_output=True, text=True, check=True)
    return result.stdout.strip().splitlines()[-1]


@pytest.mark.parametrize("obs_type,object_set,robot", [
    ("pixels", "cube", "kuka"), ("state", "train", "kuka"), ("pixels", "cube", "panda")])
def test_bit_identical_across_fresh_processes(obs_type, object_set, robot):
    first = _episode_digest(obs_type, object_set, robot)
    assert first == _episode_digest(obs_type, object_set, robot)


def _rollout(env, seed: int, steps: int = 15) -> bytes:
    observations, _ = env.reset(seed=seed)
    digest = hashlib.sha256(observations["joint_0"].tobytes())
    rng = np.random.default_rng(seed)
    for _ in range(steps):
        if not env.agents:
            break
        observations, *_ = env.step({a: int(rng.integers(3)) for a in env.agents})
        digest.update(observations["joint_0"].tobytes())
    return digest.digest()


@pytest.mark.parametrize("robot", ["kuka", "panda"])
def test_episode_does_not_depend_on_the_episodes_before_it(robot):
    env = make_env(object_set="train", robot=robot)
    first = _rollout(env, seed=21)
    for other in (1, 2, 3, 4):
        _rollout(env, seed=other)
    assert _rollout(env, seed=21) == first
    assert _rollout(make_env(object_set="train", robot=robot), seed=21) == first


def test_different_seeds_place_the_object_differently():
    env = make_env()
    env.reset(seed=1)
    first = env.scene.object_positions().copy()
    env.reset(seed=2)
    assert not np.allclose(first, env.scene.object_positions())
