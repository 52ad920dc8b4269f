"""The object probe: an auxiliary loss that trains an image encoder to see where the object lies
relative to the gripper (`marl_arm/trainers/object_probe.py`), in training only."""
from __future__ import annotations

import pytest
import torch
from torchrl.envs.utils import check_env_specs

from marl_arm.envs.observations import field_indices, state_fields
from marl_arm.trainers import TrainConfig, Trainer
from marl_arm.trainers.batched_env import ArmGraspBatchEnv
from marl_arm.trainers.metrics import read_metrics
from marl_arm.trainers.object_probe import OFFSET_SCALE_M, FeatureTap, ObjectProbe
from marl_arm.trainers.trainer import evaluate_run
from reference.cases import TINY, tiny_config

PIXELS = dict(obs_type="pixels_proprio", model="cnn", image_size=32)


def test_the_offset_indices_are_the_state_fields_object_offsets():
    fields = dict(state_fields(2))
    assert len(field_indices(2, ("object_offsets",))) == fields["object_offsets"] == 6
    # after 7 angles, 3 grasp point, 1 height
    assert field_indices(1, ("object_offsets",)) == [11, 12, 13]
    with pytest.raises(ValueError, match="no field \\['object_pose'\\]"):
        field_indices(1, ("object_pose",))


@pytest.mark.parametrize("face", ["single", "vector"])
def test_a_single_agent_batch_env_carries_the_state_when_asked(face):
    config = TrainConfig.from_options(algo="dqn", **PIXELS).env
    env = ArmGraspBatchEnv(face, config, [3, 4], with_state=True)
    check_env_specs(env)
    env.reseed([3, 4])
    torch.manual_seed(0)  # the random actions
    rollout = env.rollout(5, break_when_any_done=False)
    assert rollout["state"].shape == (2, 5, env.envs[0].parallel_env.state_space.shape[0])
    now = torch.stack([torch.as_tensor(e.parallel_env.state()) for e in env.envs])
    assert torch.equal(rollout["next", "state"][:, -1], now)  # 5 steps: no episode has ended
    torch.manual_seed(0)
    plain = ArmGraspBatchEnv(face, config, [3, 4]).rollout(5, break_when_any_done=False)
    assert "state" not in plain.keys()
    assert torch.equal(plain["pixels"], rollout["pixels"])  # the same episodes


def test_the_tap_keeps_only_passes_with_gradients():
    encoder = torch.nn.Linear(4, 3)
    tap = FeatureTap(encoder)
    with torch.no_grad():
        encoder(torch.ones(2, 4))
    with pytest.raises(RuntimeError, match="no image features"):
        tap.take()
    out = encoder(torch.ones(2, 4))
    assert tap.take() is out
    with pytest.raises(RuntimeError):
        tap.take()  # forgotten once taken


def test_the_probe_learns_the_offsets_from_features_that_hold_them():
    torch.manual_seed(0)
    probe = ObjectProbe(features=8, num_objects=1)
    state = torch.zeros(256, 15)
    state[:, 11:14] = torch.randn(256, 3) * OFFSET_SCALE_M
    features = torch.cat([state[:, 11:14] / OFFSET_SCALE_M, torch.randn(256, 5)], dim=-1)
    optimizer = torch.optim.Adam(probe.parameters(), lr=0.05)
    first = None
    for _ in range(300):
        loss, rms_cm = probe(features, state)
        first = first if first is not None else float(rms_cm)
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
    assert float(rms_cm) < 0.5 < first  # cm


def _tiny(tmp_path, name: str, algo: str = "dqn", **changes):
    return tiny_config({**TINY, **PIXELS, "algo": algo, **changes}, str(tmp_path / name))


@pytest.mark.parametrize("algo", ["dqn", "vdn", "ppo", "mappo"])
def test_the_probe_trains_the_encoder_and_the_policy_acts_without_state(tmp_path, algo):
    probed = Trainer(_tiny(tmp_path, "probed", algo, object_probe=1.0))
    probed.run()
    logged = [r["object_probe_cm"] for r in read_metrics(probed.config.out)
              if r["kind"] == "train" and "object_probe_cm" in r]
    assert logged and all(error > 0 for error in logged)
    assert "object_probe.head.weight" in probed.agent.loss.state_dict()  # checkpointed
    assert evaluate_run(probed.config.out, 2)["episodes"] == 2  # the policy needs no state


def test_a_probed_run_collects_in_two_processes(tmp_path):
    """The policy with the probe's hook on its encoder travels to collector processes."""
    config = _tiny(tmp_path, "two", "dqn", object_probe=1.0, workers=2, frames=400,
                   frames_per_batch=200)
    Trainer(config).run()
    assert [r["frames"] for r in read_metrics(config.out) if r["kind"] == "train"] == [200, 400]


@pytest.mark.parametrize("algo", ["dqn", "ppo"])
def test_the_probe_term_sends_its_gradient_into_the_image_encoder(tmp_path, algo):
    """The term is computed from the features of the loss's own online pass: its gradient
    reaches the encoder's first layer (the actor's, for PPO) and nothing of a critic."""
    from marl_arm.models.encoders import image_encoders
    from marl_arm.trainers.trainer import build_agent

    config = _tiny(tmp_path, "grad", algo, object_probe=1.0)
    agent = build_agent(config)
    env = ArmGraspBatchEnv(config.face, config.env, [0, 1], with_state=True)
    with torch.no_grad():  # as a collector acts
        rollout = env.rollout(6, agent.collector_policy, break_when_any_done=False)
    batch = agent.process_batch(rollout).reshape(-1)
    agent.loss(batch)
    agent.loss.zero_grad()
    agent.probe(batch).backward()
    (encoder,) = image_encoders(agent.policy)
    first = next(encoder.parameters())
    assert first.grad is not None and first.grad.abs().sum() > 0
    assert agent.probe.probe.head.weight.grad.abs().sum() > 0
    critic = getattr(agent, "critic", None)
    if critic is not None:
        assert all(p.grad is None or not p.grad.any() for p in critic.parameters())


def test_the_probe_is_refused_without_an_image():
    with pytest.raises(ValueError, match="object_probe reads image features"):
        TrainConfig.from_options(algo="dqn", object_probe=1.0)
    for algo in ("dqn", "ppo"):
        with pytest.raises(ValueError, match="object_probe must be >= 0"):
            TrainConfig.from_options(algo=algo, object_probe=-1.0, **PIXELS)
    with pytest.raises(ValueError, match="the network has 3: it needs share_params"):
        Trainer(tiny_config({**TINY, **PIXELS, "algo": "vdn", "object_probe": 1.0,
                             "share_params": False}, "/tmp/unused-probe-run"))
