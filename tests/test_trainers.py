"""Every algorithm trains for a few hundred frames on the real env; checkpoints and resume."""
from __future__ import annotations

import json
import math
import os

import pytest
import torch

from conftest import kill_cli_when
from marl_arm.cli import main as cli_main
from marl_arm.trainers import ALGORITHMS, TrainConfig, Trainer
from marl_arm.trainers.checkpoint import load_checkpoint
from marl_arm.trainers.metrics import read_metrics
from marl_arm.trainers.trainer import evaluate_run

TINY = dict(frames=300, frames_per_batch=100, eval_every=200, eval_episodes=2, batch_size=32,
            updates_per_batch=2, ppo_epochs=1, max_cycles=15, object_set="cube",
            buffer_size=1000)


def tiny(tmp_path, **changes) -> TrainConfig:
    settings = {**TINY, "out": str(tmp_path / "run"), **changes}
    return TrainConfig(**settings)


@pytest.mark.parametrize("obs_type", ["state", "pixels"])
@pytest.mark.parametrize("algo", sorted(ALGORITHMS))
def test_every_algorithm_trains_and_evaluates(tmp_path, algo, obs_type):
    model = "mlp" if obs_type == "state" else "cnn"
    config = tiny(tmp_path, algo=algo, obs_type=obs_type, model=model, image_size=32)
    final = Trainer(config).run()
    rows = read_metrics(config.out)
    train_rows = [r for r in rows if r["kind"] == "train"]
    assert [r["frames"] for r in train_rows] == [100, 200, 300]
    assert all(math.isfinite(r["loss"]) for r in train_rows[1:])
    assert [r["frames"] for r in rows if r["kind"] == "eval"] == [200, 300]
    assert 0.0 <= final["success_rate"] <= 1.0 and final["episodes"] == 2
    for name in ("config.json", "checkpoint.pt", "final_eval.json"):
        assert os.path.exists(os.path.join(config.out, name))
    assert os.listdir(os.path.join(config.out, "tensorboard"))


@pytest.mark.parametrize("algo", ["ppo", "mappo"])
def test_continuous_policy_gradient(tmp_path, algo):
    Trainer(tiny(tmp_path, algo=algo, continuous=True)).run()


@pytest.mark.parametrize("changes", [dict(replay=False), dict(prioritized=True),
                                     dict(prefetch=2), dict(memmap=True),
                                     dict(share_params=False, algo="vdn"),
                                     dict(target_update_period=3, huber=False)])
def test_replay_and_parameter_options(tmp_path, changes):
    final = Trainer(tiny(tmp_path, **{"algo": "dqn", **changes})).run()
    assert final["episodes"] == 2


def test_two_collector_workers(tmp_path):
    config = tiny(tmp_path, algo="iql", workers=2, frames=400, frames_per_batch=200)
    Trainer(config).run()
    assert [r["frames"] for r in read_metrics(config.out) if r["kind"] == "train"] == [200, 400]


def _train_until_killed(config: TrainConfig) -> None:
    """Run `marl-arm train` for `config` in a child process and SIGKILL it after a checkpoint."""
    options = [f"--{k.replace('_', '-')}={v}" for k, v in config.to_dict().items()
               if not isinstance(v, bool)]
    options += [f"--{'' if v else 'no-'}{k.replace('_', '-')}" for k, v in
                config.to_dict().items() if isinstance(v, bool)]
    kill_cli_when(["train", *options], os.path.join(config.out, "checkpoint.pt"))


@pytest.mark.parametrize("algo", ["dqn", "vdn"])
def test_a_killed_run_resumes_into_the_uninterrupted_one(tmp_path, algo):
    """Killed after a checkpoint and resumed, a run learns exactly what the uninterrupted one
    does: same counters, same losses, same evaluations, same weights."""
    whole = tiny(tmp_path, algo=algo, frames=400, out=str(tmp_path / "whole"))
    Trainer(whole).run()
    part = whole.replace(out=str(tmp_path / "part"))
    _train_until_killed(part)
    assert load_checkpoint(part.out)["counters"]["frames"] < part.frames  # killed mid-run
    Trainer(part, resume=True).run()
    resumed, straight = load_checkpoint(part.out), load_checkpoint(whole.out)
    for key in ("frames", "updates", "batches", "next_eval", "segments"):
        assert resumed["counters"][key] == straight["counters"][key], key
    histories = [[(r["kind"], r["frames"], r.get("loss"), r.get("success_rate"),
                   r.get("first_seed")) for r in read_metrics(out)]
                 for out in (part.out, whole.out)]
    assert histories[0] == histories[1]
    weights = [c["modules"]["loss"] for c in (resumed, straight)]
    for name, tensor in weights[1].items():
        assert torch.equal(weights[0][name], tensor), name


def test_a_replay_buffer_too_big_for_memory_is_refused(tmp_path):
    config = tiny(tmp_path, obs_type="pixels", model="cnn", buffer_size=10**9 // 100)
    with pytest.raises(ValueError, match="buffer_size"):
        Trainer(config)


def test_a_run_directory_is_not_overwritten(tmp_path):
    config = tiny(tmp_path, algo="dqn", frames=100, eval_every=100)
    Trainer(config).run()
    with pytest.raises(ValueError, match="resume"):
        Trainer(config)


def test_resume_refuses_a_changed_config(tmp_path):
    config = tiny(tmp_path, algo="dqn", frames=100, eval_every=100)
    Trainer(config).run()
    with pytest.raises(ValueError, match="lr"):
        Trainer(config.replace(lr=0.1), resume=True)


@pytest.mark.parametrize("changes,match", [
    (dict(algo="sarsa"), "algo"), (dict(model="cnn"), "does not fit"),
    (dict(obs_type="pixels", model="mlp"), "does not fit"), (dict(frames=0), "frames"),
    (dict(continuous=True, algo="dqn"), "continuous"), (dict(lr=0.0), "lr"),
    (dict(seed=5000), "seed"), (dict(device="tpu"), "device"),
    (dict(num_joints=9), "num_joints"), (dict(frames_per_batch=500, frames=100), "exceeds"),
    (dict(frames=100_000, eval_every=50, frames_per_batch=50), "segments"),
    (dict(obs_type="pixels", model="cnn", image_size=16), "image_size"),
])
def test_bad_config_is_refused(changes, match):
    with pytest.raises(ValueError, match=match):
        TrainConfig(**changes)


def test_cli_refuses_bad_values_before_any_work(tmp_path, capsys):
    out = tmp_path / "never"
    with pytest.raises(SystemExit) as exit_info:
        cli_main(["train", "--algo", "dqn", "--lr", "-1", "--out", str(out)])
    assert exit_info.value.code == 2
    assert "lr" in capsys.readouterr().err
    assert not out.exists()


def test_cli_train_then_eval(tmp_path, capsys):
    out = str(tmp_path / "cli")
    cli_main(["train", "--algo", "iql", "--frames", "200", "--frames-per-batch", "100",
              "--eval-every", "200", "--eval-episodes", "2", "--max-cycles", "10", "--out", out])
    assert json.load(open(os.path.join(out, "config.json")))["algo"] == "iql"
    cli_main(["eval", out, "--episodes", "3"])
    assert "over 3 episodes from seed 1000000" in capsys.readouterr().out
    assert evaluate_run(out, 2)["episodes"] == 2


def test_state_standardisation_keeps_held_joints_and_far_reaches_in_range():
    """A held joint's 0.04 rad sag and a 10 cm reach beyond the random rollout are a few
    standard deviations at most, not hundreds (which made a trained DQN collapse)."""
    from marl_arm.trainers.normalization import state_statistics

    mean, std = state_statistics(TrainConfig(algo="dqn"))
    sag = mean.clone()
    sag[2] += 0.04           # J2, held at its home angle: its raw std is about 1e-4 rad
    sag[7] += 0.10           # grasp point x, 10 cm further out than the rollout's mean
    z = ((sag - mean) / std).abs()
    assert z.max() <= 2.0, z
