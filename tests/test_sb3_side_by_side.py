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


@pytest.mark.parametrize("ours,sb3,goal", [
    ([0.9, 0.85, 0.95, 0.9, 0.88], [0.5, 0.6, 0.55, 0.4, 0.5], "met, ours better"),
    ([0.7, 0.8, 0.6, 0.75, 0.65], [0.72, 0.78, 0.62, 0.7, 0.68], "not shown otherwise: not "
                                                                  "separable"),
    ([0.5, 0.6, 0.55, 0.4, 0.5], [0.9, 0.85, 0.95, 0.9, 0.88], "not met, SB3 better"),
])
def test_the_success_goal_is_judged_from_the_seeds_as_a_finding_is(ours, sb3, goal):
    rows = [{"algo": "dqn", "library": library, "final": {"success_rate": rate}}
            for library, rates in (("ours", ours), ("sb3", sb3)) for rate in rates]
    summary = [{"algo": "dqn", "library": library, "wall_ratio_ours_over_sb3": 0.9,
                "success_iqm": float(np.mean(rates))}
               for library, rates in (("ours", ours), ("sb3", sb3))]
    (line,) = side.verdicts({"rows": rows, "summary": summary})
    assert line.startswith("- `dqn`: ours / SB3 wall clock 0.90 (goal at most 0.5: not met)")
    assert line.endswith(f"at 5 vs 5 seeds (goal at least as high: {goal}).")


def test_sb3_as_ours_changes_just_the_named_ppo_settings():
    pytest.importorskip("stable_baselines3")
    default, venv = side.build_sb3("ppo", seed=0)
    venv.close()
    changed, venv = side.build_sb3("ppo", seed=0, as_ours=("init", "adam-eps", "grad-clip"))
    venv.close()
    assert default.policy.ortho_init and not changed.policy.ortho_init
    assert changed.policy.optimizer.defaults["eps"] == 1e-8 != \
        default.policy.optimizer.defaults["eps"]
    assert (default.max_grad_norm, changed.max_grad_norm) == (0.5, 1.0)
    assert changed.policy.net_arch == default.policy.net_arch  # the rest stays SB3's setting


@pytest.mark.parametrize("algo", ["dqn", "ppo"])
def test_sb3_with_ours_fixed_statistics_standardises_as_ours_and_never_updates(algo):
    """`--sb3-as-ours fixed-stats`: SB3's observation is (state - mean) / std with ours' fixed
    statistics for the seed, through training steps too."""
    pytest.importorskip("stable_baselines3")
    from marl_arm.trainers import TrainConfig
    from marl_arm.trainers.normalization import state_statistics

    model, venv = side.build_sb3(algo, seed=3, as_ours=(side.FIXED_STATS,))
    try:
        mean, std = state_statistics(TrainConfig.from_options(algo=algo, seed=3))
        model.learn(total_timesteps=16)
        state = venv.get_original_obs()
        expected = (state - mean.double().numpy()) / std.double().numpy()
        np.testing.assert_allclose(venv.normalize_obs(state), expected, rtol=1e-6)
        np.testing.assert_allclose(venv.obs_rms.mean, mean.double().numpy())
    finally:
        venv.close()


def test_ppo_only_settings_refuse_dqn_in_one_line(monkeypatch, capsys):
    monkeypatch.setattr(sys, "argv", ["sb3_side_by_side.py", "--algos", "dqn", "ppo",
                                      "--sb3-as-ours", "init", side.FIXED_STATS])
    with pytest.raises(SystemExit) as stop:
        side.main()
    assert stop.value.code == 2
    assert "--sb3-as-ours init changes PPO's settings only" in capsys.readouterr().err


def test_ours_as_sb3_trains_ours_with_just_the_named_settings_changed(tmp_path):
    """`--ours-as-sb3 one-env`: ours' run collects from one env; the rest of its config is
    ours' default (a short real run, its config.json read back)."""
    import json

    from marl_arm.trainers import TrainConfig

    row = side.run_ours("ppo", 0, 200, 2, str(tmp_path / "run"), ("one-env",))
    assert row["frames"] == 200
    config = json.loads((tmp_path / "run" / "config.json").read_text())
    default = TrainConfig.from_options(algo="ppo").to_dict()
    assert config["num_envs"] == 1 != default["num_envs"]
    assert config["batch_size"] == default["batch_size"] and config["lr"] == default["lr"]


def test_sb3_env_share_times_the_env_inside_sb3s_training_and_writes_its_record(tmp_path):
    """`benchmarks/sb3_env_share.py`: every training frame is one timed env step, the env's time
    is part of the wall clock, and the record and its table land side by side."""
    pytest.importorskip("stable_baselines3")
    share = importlib.import_module("sb3_env_share")
    row = share.measure("dqn", seed=0, frames=320)  # SB3's DQN collects 8 frames at a time
    assert row["frames"] == 320
    assert 0 < row["env_s"] < row["train_s"] and row["env_share"] == row["env_s"] / row["train_s"]
    from marl_arm.atomic import write_record
    from marl_arm.provenance import provenance

    record = {"command": "python benchmarks/sb3_env_share.py", "frames": 320, "note": "",
              "rows": [row], "bounds": {"dqn": row["env_share"]}, "sb3_version": "2.9.2",
              **provenance()}
    write_record(tmp_path, "sb3_env_share", record, share.markdown(record))
    table = (tmp_path / "sb3_env_share.md").read_text()
    assert f"| dqn | 0 | 320 | {row['train_s']:.1f} |" in table
    assert f"the lowest share per algorithm, dqn {row['env_share']:.0%}." in table
    assert (tmp_path / "sb3_env_share.json").exists()
