"""What every algorithm is to the training loop: a config of its own fields and an `Algorithm`.

The loop in `marl_arm.trainers.trainer` never asks which algorithm it runs. It builds the
algorithm's parts once (`Algorithm(config, env, state_stats)`), collects with
`collector_policy`, hands every collected batch to `learn`, evaluates `policy`, and checkpoints
`modules()` and `buffer`. An algorithm says what it is through class attributes (its face of the
env, on- or off-policy, continuous actions, whether it reads `state()`) and owns the rest: its
networks, loss, exploration, replay buffer and batch hooks; after learning from a batch the loop
runs `standardized_networks()` over it, so that their input statistics follow the data.

Adding one is one module defining an `AlgorithmConfig` subclass (only its own fields, each with
`help`) and an `Algorithm` subclass, plus one entry in `marl_arm.trainers.algorithms.ALGORITHMS`.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, ClassVar

import torch
from tensordict import TensorDictBase

from marl_arm.models import JointNetwork, SingleNetwork

if TYPE_CHECKING:
    from torchrl.data import ReplayBuffer
    from torchrl.envs import EnvBase

    from marl_arm.trainers.config import TrainConfig

FACES = ("single", "vector", "joint")  # Discrete(n**m), MultiDiscrete([n]*m) or Box, per joint


def option(default, help: str):
    """A config field with its `--help` line."""
    return field(default=default, metadata={"help": help})


@dataclass(frozen=True)
class AlgorithmConfig:
    """The fields one algorithm (or family) adds to the training config; subclasses declare
    them with `option(default, help)` and validate them in `__post_init__`."""

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)


class Algorithm:
    """The parts of one algorithm, built for one training config and one probe env.

    Class attributes (the algorithm's capabilities):
        name: what users type (`--algo`).
        config_class: its `AlgorithmConfig` subclass.
        face: the env view it trains on, one of `FACES`.
        on_policy: learns from the freshest batch only (no replay buffer).
        supports_continuous: can act on `continuous=True` envs (`Box` actions).
        needs_state: reads the global `state()` (a centralised critic or a mixer); the state
            statistics are then computed for it even on pixels.

    Attributes set by `__init__`:
        keys: the env view's `EnvKeys`.
        policy: deterministic `TensorDictModule` (observation -> action); what evaluation runs.
        collector_policy: what collection runs (with exploration).
        loss: the TorchRL loss module; it owns every trained parameter.
        buffer: the replay buffer, or None.
    """

    name: ClassVar[str]
    config_class: ClassVar[type[AlgorithmConfig]]
    face: ClassVar[str]
    on_policy: ClassVar[bool]
    supports_continuous: ClassVar[bool] = False
    needs_state: ClassVar[bool] = False

    def __init__(self, config: TrainConfig, env: EnvBase, state_stats: tuple | None):
        self.config, self.state_stats = config, state_stats
        self.buffer: ReplayBuffer | None = None

    @classmethod
    def collects_state(cls, config: TrainConfig) -> bool:
        """Whether the collected batches carry `state()` beside the observation (the joint
        face's always do): for a learner that reads it in training, never in acting (a
        critic or mixer, `needs_state`, or the object probe, `trainers/object_probe.py`)."""
        return cls.needs_state or getattr(config.algorithm, "object_probe", 0) > 0

    def process_batch(self, batch: TensorDictBase) -> TensorDictBase:
        """Prepare a collected batch, shape [workers, frames] or [frames], before learning."""
        return batch

    def learn(self, batch: TensorDictBase, optimizer: torch.optim.Optimizer) -> list[float]:
        """Learn from one processed, flattened batch; returns the loss of every update."""
        raise NotImplementedError

    def after_batch(self, frames: int) -> dict:
        """Step schedules by the `frames` just collected; returns values to log."""
        return {}

    def standardized_networks(self) -> list[torch.nn.Module]:
        """The `TensorDictModule`s whose running standardisations follow the collected batches
        (`marl_arm.models.standardize`); the trainer runs each over every batch it learnt
        from. By default the policy."""
        return [self.policy]

    def modules(self) -> dict:
        """Everything whose state a checkpoint keeps (modules, and any other object with
        `state_dict` and `load_state_dict`), by name."""
        return {"loss": self.loss}


def check_positive_int(name: str, value) -> None:
    """Refuse anything but an int >= 1, naming `name`."""
    if isinstance(value, bool) or not isinstance(value, int) or value < 1:
        raise ValueError(f"{name} must be a positive integer, got {value!r}")


def check_unit_interval(name: str, value, allow_zero: bool = False) -> None:
    """Refuse `value` outside (0, 1] (or [0, 1] with `allow_zero`), naming `name`."""
    if not (0.0 <= value <= 1.0) or (value == 0.0 and not allow_zero):
        interval = "[0, 1]" if allow_zero else "(0, 1]"
        raise ValueError(f"{name} must be in {interval}, got {value}")


def check_non_negative(name: str, value) -> None:
    """Refuse a number below 0 (or NaN), naming `name`."""
    if not value >= 0:
        raise ValueError(f"{name} must be >= 0, got {value}")


def check_non_negative_int(name: str, value) -> None:
    """Refuse anything but an int >= 0, naming `name`."""
    if isinstance(value, bool) or not isinstance(value, int) or value < 0:
        raise ValueError(f"{name} must be an integer >= 0, got {value!r}")


def face_network(config: TrainConfig, face: str, obs_shape: tuple[int, ...], outputs: int,
                 input_stats: tuple | None, proprio_stats: tuple | None) -> torch.nn.Module:
    """The network of `config` on `face` with `outputs` per agent: (..., outputs) for the whole
    arm, (..., m, outputs) for the joint face, whose `obs_shape` is one agent's (the agents'
    images are the same camera's, so it encodes one)."""
    options = dict(input_stats=input_stats, proprio_stats=proprio_stats,
                   hidden_head=config.head == "mlp", precision=config.precision)
    if face == "joint":
        return JointNetwork(config.model, obs_shape, outputs, config.env.num_joints,
                            config.algorithm.share_params, shared_image=True, **options)
    return SingleNetwork(config.model, obs_shape, outputs, **options)
