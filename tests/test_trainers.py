"""Every algorithm trains on the real env and learns what it learned before the algorithms
became classes (`tests/reference/`); replay options act; checkpoints, resume and the CLI."""
from __future__ import annotations

import json
import math
import os
import re

import pytest
import torch

from conftest import kill_cli_when
from marl_arm.cli import main as cli_main
from marl_arm.provenance import numerics_kind
from marl_arm.trainers import TrainConfig, Trainer
from marl_arm.trainers.checkpoint import load_checkpoint
from marl_arm.trainers.metrics import read_metrics
from marl_arm.trainers.trainer import evaluate_run
from reference.cases import REFERENCE_CASES, TINY, run_case, tiny_config

with open(os.path.join(os.path.dirname(__file__), "reference", "reference_runs.json")) as _f:
    REFERENCE = json.load(_f)


def tiny(tmp_path, algo: str = "dqn", **changes) -> TrainConfig:
    return tiny_config({**TINY, "algo": algo, **changes}, str(tmp_path / "run"))


def _close(got, want) -> bool:
    """Equal, floats to a relative 1e-6 (the same arithmetic, summed in another order)."""
    if isinstance(got, float) and isinstance(want, float):
        return math.isclose(got, want, rel_tol=1e-6, abs_tol=1e-9)
    if isinstance(got, (list, tuple)) and isinstance(want, (list, tuple)):
        return len(got) == len(want) and all(_close(a, b) for a, b in zip(got, want))
    if isinstance(got, dict) and isinstance(want, dict):
        return got.keys() == want.keys() and all(_close(got[k], want[k]) for k in got)
    return got == want


@pytest.mark.parametrize("case", sorted(REFERENCE_CASES))
def test_a_seeded_run_learns_exactly_the_reference_curve(tmp_path, case):
    """Same seed and config: the same losses, epsilons, evaluations and final weights as the
    run recorded before the restructuring (`tests/reference/record.py`)."""
    kind = numerics_kind()
    if case not in REFERENCE.get(kind, {}):
        pytest.skip(f"{case} is not recorded on a {kind} CPU (numpy, OpenBLAS and torch pick "
                    f"their kernels by CPU): python tests/reference/record.py {case}")
    out = str(tmp_path / "run")
    got = run_case(REFERENCE_CASES[case], out)
    want = REFERENCE[kind][case]
    train_rows = [r for r in got["rows"] if r["kind"] == "train"]
    assert [r["frames"] for r in train_rows] == [100, 200, 300]
    assert [r["frames"] for r in got["rows"] if r["kind"] == "eval"] == [200, 300]
    for row, reference in zip(got["rows"], want["rows"]):
        assert _close(row, reference), (row, reference)
    assert len(got["rows"]) == len(want["rows"])
    assert _close(got["weights"], want["weights"])
    for name in ("config.json", "checkpoint.pt", "final_eval.json"):
        assert os.path.exists(os.path.join(out, name))
    assert os.listdir(os.path.join(out, "tensorboard"))


@pytest.mark.parametrize("algo", ["dqn", "iql", "vdn", "qmix"])
def test_prioritized_replay_updates_the_priorities(tmp_path, algo):
    trainer = Trainer(tiny(tmp_path, algo, prioritized=True, frames=100, eval_every=100))
    trainer.run()
    stored = len(trainer.buffer)
    priorities = trainer.buffer.sampler._sum_tree[torch.arange(stored)]
    assert stored == 100 and torch.as_tensor(priorities).unique().numel() > 10


@pytest.mark.parametrize("algo", ["dqn", "vdn", "qmix"])
def test_a_prioritized_td_loss_is_the_importance_weighted_mean(tmp_path, algo):
    """A minibatch whose importance weights are all on one transition has that transition's
    loss; equal weights give the plain mean (`iql` weighs each agent as its transition:
    `IQL.update`, run by the test above)."""
    trainer = Trainer(tiny(tmp_path, algo, prioritized=True, frames=100, eval_every=100))
    trainer.run()
    loss = trainer.agent.loss
    minibatch = trainer.buffer.sample()
    with torch.no_grad():
        plain = float(loss(minibatch.exclude("priority_weight"))["loss"])
        even = float(loss(minibatch.set("priority_weight", torch.full((len(minibatch),), 0.3)))
                     ["loss"])
        alone = float(loss(minibatch.set("priority_weight", torch.eye(len(minibatch))[2]))
                      ["loss"])
        third = float(loss(minibatch[2:3].exclude("priority_weight"))["loss"])
    assert math.isclose(even, plain, rel_tol=1e-5) and math.isclose(alone, third, rel_tol=1e-5)
    assert not math.isclose(alone, plain, rel_tol=1e-3)


def test_prioritized_vdn_without_double_q_is_refused(tmp_path):
    with pytest.raises(ValueError, match="prioritized replay with vdn needs double_dqn"):
        Trainer(tiny(tmp_path, "vdn", prioritized=True, double_dqn=False))


def test_a_memmap_buffer_lives_in_files_that_read_back(tmp_path):
    trainer = Trainer(tiny(tmp_path, memmap=True, frames=100, eval_every=100))
    trainer.run()
    observation = trainer.buffer.storage._storage.get("observation")
    assert observation.filename.startswith(os.path.join(trainer.config.out, "replay"))
    on_disk = torch.from_file(observation.filename, size=observation.numel(),
                              dtype=observation.dtype).reshape(observation.shape)
    assert torch.equal(on_disk[:100], trainer.buffer[:100]["observation"])


def test_prefetch_samples_ahead_in_threads(tmp_path):
    trainer = Trainer(tiny(tmp_path, prefetch=2, frames=100, eval_every=100))
    trainer.run()
    assert trainer.buffer._prefetch_cap == 2 and len(trainer.buffer._prefetch_queue) > 0


@pytest.mark.parametrize("updates,copied", [(2, False), (3, True)])
def test_a_hard_target_copy_happens_every_period(tmp_path, updates, copied):
    """With a copy every 3 updates the target equals the online network after 3 updates and
    differs from it after 2."""
    config = tiny(tmp_path, target_update_period=3, updates_per_batch=updates, frames=100,
                  eval_every=100)
    trainer = Trainer(config)
    trainer.run()
    loss = trainer.agent.loss
    online = loss.value_network_params.flatten_keys()
    target = loss.target_value_network_params.flatten_keys()
    same = all(torch.equal(online[k], target[k]) for k in online.keys())
    assert trainer.counters["updates"] == updates and same == copied


def _train_until_killed(config: TrainConfig) -> None:
    """Run `marl-arm train` for `config` in a child process and SIGKILL it after a checkpoint."""
    kill_cli_when(["train", *_cli_options(config)], os.path.join(config.out, "checkpoint.pt"))


def _cli_options(config: TrainConfig) -> list[str]:
    options = config.to_options()
    flags = [f"--{k.replace('_', '-')}={v}" for k, v in options.items()
             if not isinstance(v, bool)]
    return flags + [f"--{'' if v else 'no-'}{k.replace('_', '-')}" for k, v in options.items()
                    if isinstance(v, bool)]


@pytest.mark.parametrize("algo,changes", [
    ("dqn", {}), ("vdn", {}),
    # a hard target copy every 3 updates: the checkpoint (4 updates in) falls between copies,
    # so a resume that lost the copy counter would copy at other updates
    ("vdn", dict(target_update_period=3)),
    # the pixel recipe's random shifts (torch's RNG, checkpointed) and n-step transitions
    ("dqn", dict(obs_type="pixels", model="drq", image_size=32, augment_pad=2, n_steps=3)),
    # the headline's pixel setting on many objects: the resumed process starts with an empty
    # object cache, and renders the wrist camera's view too
    ("dqn", dict(object_set="train", obs_type="pixels", model="cnn", image_size=32,
                 wrist_camera=True, augment_pad=2, n_steps=3)),
], ids=["dqn", "vdn", "vdn-hard-target", "dqn-pixels-shift-n3",
        "dqn-wrist-camera-training-objects"])
def test_a_killed_run_resumes_into_the_uninterrupted_one(tmp_path, algo, changes):
    """Killed after a checkpoint and resumed, a run learns exactly what the uninterrupted one
    does: same counters, same losses, same evaluations, same weights."""
    whole = tiny(tmp_path, algo=algo, frames=400, **changes).replace(
        out=str(tmp_path / "whole"))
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


def test_a_run_sets_its_torch_threads(tmp_path):
    before = torch.get_num_threads()
    try:
        Trainer(tiny(tmp_path, frames=100, eval_every=100, torch_threads=1))
        assert torch.get_num_threads() == 1
    finally:
        torch.set_num_threads(before)


def test_a_run_directory_is_not_overwritten(tmp_path):
    config = tiny(tmp_path, frames=100, eval_every=100)
    Trainer(config).run()
    with pytest.raises(ValueError, match="resume"):
        Trainer(config)


@pytest.mark.parametrize("changes,named", [(dict(lr=0.1), "['lr']"),
                                           (dict(max_cycles=20, eps_end=0.1),
                                            "['eps_end', 'max_cycles']")])
def test_resume_refuses_a_changed_config(tmp_path, changes, named):
    config = tiny(tmp_path, frames=100, eval_every=100)
    Trainer(config).run()
    with pytest.raises(ValueError, match=re.escape(f"other values of {named}")):
        Trainer(config.replace(**changes), resume=True)


@pytest.mark.parametrize("changes,match", [
    (dict(algo="sarsa"), "algo"), (dict(model="cnn"), "does not fit"),
    (dict(obs_type="pixels", model="mlp"), "does not fit"), (dict(frames=0), "frames"),
    (dict(continuous=True, algo="dqn"), "continuous"), (dict(lr=0.0), "lr"),
    (dict(seed=5000), "seed"), (dict(device="tpu"), "device"),
    (dict(num_joints=9), "num_joints"), (dict(frames_per_batch=500, frames=100), "exceeds"),
    (dict(frames=100_000, eval_every=50, frames_per_batch=50), "segments"),
    (dict(obs_type="pixels", model="cnn", image_size=16), "image_size"),
    (dict(algo="dqn", ppo_epochs=2), "ppo_epochs is not an option of 'dqn'"),
    (dict(algo="ppo", buffer_size=10), "buffer_size is not an option of 'ppo'"),
    (dict(algo="dqn", share_params=False), "share_params is not an option of 'dqn'"),
    (dict(algo="vdn", mixing_embed_dim=8), "mixing_embed_dim is not an option of 'vdn'"),
    (dict(epochs=3), "epochs is not a training option"),
    (dict(algo="qmix", eps_fraction=0.0), "eps_fraction"),
    (dict(torch_threads=-1), "torch_threads"),
    (dict(obs_type="pixels", model="cnn", head="deep"), "head must be one of"),
    (dict(obs_type="pixels_proprio", model="mlp"), "does not fit"),
])
def test_bad_config_is_refused(changes, match):
    with pytest.raises(ValueError, match=match):
        TrainConfig.from_options(**changes)


def test_the_config_round_trips_through_its_dict_and_options():
    config = TrainConfig.from_options(algo="qmix", obs_type="pixels", model="cnn",
                                      mixing_embed_dim=16, lr=1e-3, max_cycles=30)
    assert config.env.max_cycles == 30 and config.algorithm.mixing_embed_dim == 16
    assert TrainConfig.from_dict(json.loads(json.dumps(config.to_dict()))) == config
    assert TrainConfig.from_options(**config.to_options()) == config


@pytest.mark.parametrize("argv,match", [
    (["--algo", "dqn", "--lr", "-1"], "lr"),
    (["--algo", "dqn", "--ppo-epochs", "2"], "ppo_epochs is not an option of 'dqn'"),
])
def test_cli_refuses_bad_values_before_any_work(tmp_path, capsys, argv, match):
    out = tmp_path / "never"
    with pytest.raises(SystemExit) as exit_info:
        cli_main(["train", *argv, "--out", str(out)])
    assert exit_info.value.code == 2
    assert match in capsys.readouterr().err
    assert not out.exists()


def test_cli_train_then_eval(tmp_path, capsys):
    out = str(tmp_path / "cli")
    cli_main(["train", "--algo", "iql", "--frames", "200", "--frames-per-batch", "100",
              "--eval-every", "200", "--eval-episodes", "2", "--max-cycles", "10", "--out", out])
    saved = json.load(open(os.path.join(out, "config.json")))
    assert saved["algo"] == "iql" and saved["env"]["max_cycles"] == 10
    assert saved["algorithm"]["share_params"] is True
    torch.set_num_threads(2)  # torch's default on this machine: a thread per core
    cli_main(["eval", out, "--episodes", "3"])
    assert "over 3 episodes from seed 1000000" in capsys.readouterr().out
    assert torch.get_num_threads() == saved["torch_threads"] == 1  # as the run trained
    torch.set_num_threads(2)
    cli_main(["eval", os.path.join(out, "checkpoint.pt"), "--episodes", "1"])  # a checkpoint file
    assert torch.get_num_threads() == 1
    assert evaluate_run(out, 2)["episodes"] == 2


def test_two_collector_workers_train_the_same_seeded_run_twice(tmp_path):
    """The collector processes' exploration draws are seeded: the same seed trains the same
    weights (each process's RNG is its own, so unseeded ones would differ at every run)."""
    weights = []
    for name in ("first", "second"):
        config = tiny(tmp_path / name, algo="iql", workers=2, frames=240, frames_per_batch=120)
        trainer = Trainer(config)
        trainer.run()
        assert [r["frames"] for r in read_metrics(config.out)
                if r["kind"] == "train"] == [120, 240]
        weights.append(trainer.agent.loss.state_dict())
    assert weights[0].keys() == weights[1].keys()
    for key in weights[0]:
        torch.testing.assert_close(weights[0][key], weights[1][key], rtol=0, atol=0)


def test_a_collector_starts_without_torchrl_future_warnings(tmp_path):
    """The collector is told that no policy needs recurrent env transforms: TorchRL 0.14 warns
    at every collector start when that is left unsaid (each worker process of a multi-process
    collector gets the same arguments)."""
    import warnings

    config = tiny(tmp_path, algo="iql", frames=400, frames_per_batch=200)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        Trainer(config).run()
    assert not [w for w in caught if "auto_register_policy_transforms" in str(w.message)]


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


def test_the_replay_memory_guard_counts_every_image_channel(tmp_path, monkeypatch):
    """A wrist camera's six channels need twice the memory of the tray camera's three: with
    room for the three-channel buffer but not the six-channel one, the six is refused."""
    import psutil

    from marl_arm.trainers.trainer import build_agent

    class Memory:
        available = 4.5 * 2**30  # the 3-channel buffer's 2.3 GiB fit in 80% of it, 4.6 do not

    monkeypatch.setattr(psutil, "virtual_memory", lambda: Memory())
    options = dict(obs_type="pixels", model="cnn", buffer_size=100_000)
    build_agent(tiny(tmp_path, **options))
    with pytest.raises(ValueError, match=r"buffer_size 100000 needs about 4\.6 GiB"):
        build_agent(tiny(tmp_path, **options, wrist_camera=True))
