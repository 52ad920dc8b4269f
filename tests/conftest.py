"""Shared factories: small, fast configurations of the real environment."""
from __future__ import annotations

import json
import os
import subprocess
import sys
import time

import pytest

import marl_arm  # noqa: F401  (registers the env ids)
from marl_arm.envs.arm_grasp import ArmGraspEnv

# (obs_type, continuous, num_joints): each face of the env the checkers must pass on.
ENV_VARIANTS = [
    ("state", False, 3),
    ("pixels", False, 3),
    ("state", True, 2),
    ("pixels", True, 5),
    ("state", False, 7),
    ("pixels_proprio", False, 3),
]


def variant_id(variant) -> str:
    obs_type, continuous, joints = variant
    return f"{obs_type}-{'cont' if continuous else 'disc'}-m{joints}"


def make_env(obs_type="state", continuous=False, num_joints=3, **kwargs) -> ArmGraspEnv:
    """A real ArmGraspEnv with small images, cube objects unless told otherwise."""
    kwargs.setdefault("object_set", "cube")
    kwargs.setdefault("image_size", 32)
    return ArmGraspEnv(obs_type=obs_type, continuous=continuous, num_joints=num_joints, **kwargs)


@pytest.fixture
def state_env():
    env = make_env()
    yield env
    env.close()


def kill_cli_when(argv: list[str], path: str, timeout_s: float = 300) -> None:
    """Run `marl-arm *argv` in a child process and SIGKILL it as soon as `path` exists."""
    child = subprocess.Popen([sys.executable, "-m", "marl_arm.cli", *argv],
                             stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + timeout_s
    while not os.path.exists(path):
        assert child.poll() is None, f"marl-arm {argv[0]} ended before {path} appeared"
        assert time.monotonic() < deadline, f"no {path} within {timeout_s} s"
        time.sleep(0.05)
    child.kill()
    child.wait()


def write_picks(out, picks: dict, profile: str = "quick", **evidence) -> None:
    """A sweep's `picks.json` and `meta.json` under `out/sweep`: algo -> its picked fields, as if
    a sweep under `profile` had chosen them among its whole grid at 3 seeds a point on the
    validation episodes (`evidence` overrides any of those)."""
    from marl_arm.bench.study import VALIDATION_SEED

    (out / "sweep").mkdir(parents=True)
    evidence = {"points": 6, "grid_points": 6, "seeds": 3, "first_seeds": [VALIDATION_SEED],
                **evidence}
    fields = {algo: {"fields": chosen, "label": algo, "success_iqm": 0.9, "training_min": 1,
                     "evidence": evidence}
              for algo, chosen in picks.items()}
    (out / "sweep" / "picks.json").write_text(json.dumps({"rule": "test", "picks": fields}))
    (out / "sweep" / "meta.json").write_text(json.dumps({"profile": profile}))


def poison_checkpoint(run_dir: str) -> None:
    """Fill every floating-point weight of `run_dir`'s checkpoint with NaN, as a diverged
    update leaves them: the run's next update gives a NaN loss."""
    from marl_arm.trainers.checkpoint import load_checkpoint, save_checkpoint

    payload = load_checkpoint(run_dir)
    for state in payload["modules"].values():
        for tensor in state.values():
            if hasattr(tensor, "is_floating_point") and tensor.is_floating_point():
                tensor.fill_(float("nan"))
    save_checkpoint(run_dir, payload)
