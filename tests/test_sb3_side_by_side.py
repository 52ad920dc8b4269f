"""The Stable-Baselines3 side-by-side benchmark: its refusal without the extra, and its SB3
policy adapter on the evaluation path (skipped when stable-baselines3 is not installed)."""
import importlib
import sys

import numpy as np
import pytest

import benchmarks_path  # noqa: F401 (puts benchmarks/ on the path)
from marl_arm.envs.single_agent import ArmGraspSingleAgentEnv

side = importlib.import_module("sb3_side_by_side")


def test_missing_sb3_is_one_line_naming_the_extra(monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "stable_baselines3", None)  # import raises ImportError
    with pytest.raises(SystemExit) as stop:
        side.require_sb3()
    assert stop.value.code == 2
    error = capsys.readouterr().err
    assert error.count("\n") == 1 and "pip install -e .[sb3]" in error


@pytest.mark.parametrize("algo", ["dqn", "ppo"])
def test_sb3_policy_acts_on_the_evaluation_path(algo):
    pytest.importorskip("stable_baselines3")
    model, venv = side.build_sb3(algo, seed=0)
    count = venv.obs_rms.count
    result = side.evaluate_sb3(model, venv, algo, episodes=2)
    venv.close()
    assert result["episodes"] == 2 and result["first_seed"] == side.EVAL_SEED
    assert venv.obs_rms.count == count  # evaluation reads the statistics, never updates them
    assert result["policy_ms_per_step"] > 0


def test_sb3_policy_maps_actions_as_the_env_id_does():
    pytest.importorskip("stable_baselines3")
    model, venv = side.build_sb3("dqn", seed=0)
    policy = side.SB3Policy(model, venv, "single")
    gym_env = ArmGraspSingleAgentEnv("single", **side.training_env_kwargs())
    try:
        raw = gym_env.parallel_env
        raw.reset(seed=side.EVAL_SEED)
        action, _ = model.predict(venv.normalize_obs(raw.state()[None]), deterministic=True)
        expected = gym_env.joint_actions(int(np.asarray(action)[0]))
        assert list(policy.act(raw, {}).values()) == expected
    finally:
        gym_env.close()
        venv.close()
