"""The configuration of a training run: one frozen dataclass, validated before any work starts.

`TrainConfig` holds what every run has (budget, optimiser, evaluation, seed), the task as an
`ArmGraspConfig` (`env`, never copied field by field) and the algorithm's own config
(`algorithm`, an instance of its `config_class`). `config.json` in the run directory is
`to_dict()`, nested the same way.

Users type flat options (`marl-arm train --algo ppo --obs-type pixels --ppo-epochs 2`);
`TrainConfig.from_options` sorts them into the three parts and refuses an option that belongs
to none, or to another algorithm, by name.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass

from marl_arm.envs.config import ArmGraspConfig
from marl_arm.models.encoders import CNN_MIN_IMAGE_SIZE, ENCODERS, IMAGE_ENCODERS, PRECISIONS
from marl_arm.models.networks import HEADS
from marl_arm.trainers.algorithms import ALGORITHMS, get_algorithm
from marl_arm.trainers.algorithms.base import (
    AlgorithmConfig,
    check_positive_int,
    check_unit_interval,
    option,
)

# The task every run trains on unless told otherwise: state, the cube, shaped reward, 50 steps.
TRAINING_ENV = ArmGraspConfig(obs_type="state", object_set="cube", reward_mode="shaped",
                              shaping_scale=5.0, max_cycles=50)
# Env keywords that are not training options: rendering is for watching, not for learning.
NOT_TRAINING_OPTIONS = ("render_mode",)


@dataclass(frozen=True)
class TrainConfig:
    """Everything a training run needs; see each field's help."""

    algo: str = option("dqn", "the algorithm (see `marl-arm train --help` for each one's "
                              "options)")
    env: ArmGraspConfig = option(TRAINING_ENV, "the task (ArmGraspConfig)")
    algorithm: AlgorithmConfig | None = option(None, "the algorithm's own options (None: its "
                                                     "defaults)")
    model: str = option("mlp", "mlp (state), cnn, drq, keypoints, resnet18, resnet34 or resnet50 "
                               "(pixels)")
    head: str = option("linear", "the output head over the encoder's features: linear, or "
                                 "mlp (one hidden layer of 256 ReLU units; pixels_proprio "
                                 "always has it)")
    precision: str = option("float32", "the image encoder's arithmetic: float32, or bfloat16 "
                                       "(its convolutions under bfloat16 autocast; weights, "
                                       "heads and losses stay float32; fast on CPUs with AMX "
                                       "or AVX-512 BF16, slow on others)")
    frames: int = option(60_000, "environment steps to train for")
    frames_per_batch: int = option(200, "steps collected between updates")
    seed: int = option(0, "seed of training (episodes, networks, sampling)")
    workers: int = option(1, "collector processes (1: in this process)")
    num_envs: int = option(4, "envs stepped together in each collector process (the policy "
                              "acts for all of them at once)")
    async_collection: bool = option(False, "with workers > 1, collect asynchronously")
    batch_size: int = option(128, "minibatch size")
    lr: float = option(3e-4, "Adam learning rate")
    gamma: float = option(0.95, "the learner's discount")
    eval_every: int = option(10_000, "frames between evaluations (and checkpoints)")
    eval_episodes: int = option(20, "episodes per evaluation, on seeds disjoint from training")
    eval_seed: int = option(1_000_000, "seed of the first evaluation episode")
    out: str = option("runs/latest", "run directory")
    device: str = option("cpu", "cpu or cuda")
    torch_threads: int = option(1, "torch's intra-op threads in the training process (0: "
                                   "torch's default, one per core)")

    def __post_init__(self):
        algorithm_class = get_algorithm(self.algo)
        if self.algorithm is None:
            object.__setattr__(self, "algorithm", algorithm_class.config_class())
        if not isinstance(self.algorithm, algorithm_class.config_class):
            raise TypeError(f"algorithm must be a {algorithm_class.config_class.__name__} for "
                            f"{self.algo!r}, got {type(self.algorithm).__name__}")
        if not isinstance(self.env, ArmGraspConfig):
            raise TypeError(f"env must be an ArmGraspConfig, got {type(self.env).__name__}")
        self._check_model()
        self._check_counts()
        self._check_ranges()
        if self.env.continuous and not algorithm_class.supports_continuous:
            capable = tuple(n for n, a in ALGORITHMS.items() if a.supports_continuous)
            raise ValueError(f"continuous actions need one of {capable}, not {self.algo!r}")

    def _check_model(self) -> None:
        if self.model not in ENCODERS:
            raise ValueError(f"model must be one of {ENCODERS}, got {self.model!r}")
        if self.head not in HEADS:
            raise ValueError(f"head must be one of {HEADS}, got {self.head!r}")
        if self.precision not in PRECISIONS:
            raise ValueError(f"precision must be one of {PRECISIONS}, got {self.precision!r}")
        if self.env.sees_image != (self.model in IMAGE_ENCODERS):
            raise ValueError(f"model {self.model!r} does not fit obs_type {self.env.obs_type!r}: "
                             f"use mlp for state, one of {IMAGE_ENCODERS} for pixels")
        # getattr: an algorithm written from scratch need not have the option.
        if getattr(self.algorithm, "augment_pad", 0) and not self.env.sees_image:
            raise ValueError(f"augment_pad shifts images: it needs obs_type 'pixels' or "
                             f"'pixels_proprio', not "
                             f"{self.env.obs_type!r} (use augment_pad 0)")
        if getattr(self.algorithm, "object_probe", 0) and not self.env.sees_image:
            raise ValueError(f"object_probe reads image features: it needs obs_type 'pixels' or "
                             f"'pixels_proprio', not {self.env.obs_type!r} (use object_probe 0)")
        if self.model == "cnn" and self.env.image_size < CNN_MIN_IMAGE_SIZE:
            raise ValueError(f"image_size must be at least {CNN_MIN_IMAGE_SIZE} for the cnn "
                             f"(three strided convolutions), got {self.env.image_size}")

    def _check_counts(self) -> None:
        for name in ("frames", "frames_per_batch", "workers", "num_envs", "batch_size",
                     "eval_every", "eval_episodes"):
            check_positive_int(name, getattr(self, name))
        if self.frames_per_batch > self.frames:
            raise ValueError(f"frames_per_batch ({self.frames_per_batch}) exceeds frames "
                             f"({self.frames})")
        if not 0 <= self.seed < 1000:
            raise ValueError(f"seed must be in [0, 999] (training episodes are seeded "
                             f"seed * 1000 + env), got {self.seed}")
        if self.eval_seed < 1_000_000:
            raise ValueError(f"eval_seed must be at least 1000000, above every training seed, "
                             f"got {self.eval_seed}")
        segments = -(-self.frames // min(self.eval_every, self.frames))
        if segments * self.workers * self.num_envs > 1000:
            raise ValueError(f"frames / eval_every * workers * num_envs must be at most 1000 "
                             f"(each segment between checkpoints seeds its envs afresh within "
                             f"the run's 1000 training seeds), got {segments} segments x "
                             f"{self.workers} x {self.num_envs}")
        if self.frames_per_batch % (self.workers * self.num_envs):
            raise ValueError(f"frames_per_batch ({self.frames_per_batch}) must be a multiple of "
                             f"workers x num_envs ({self.workers} x {self.num_envs}): each env "
                             f"steps the same number of times per batch")

    def _check_ranges(self) -> None:
        check_unit_interval("lr", self.lr)
        check_unit_interval("gamma", self.gamma)
        if isinstance(self.torch_threads, bool) or not isinstance(self.torch_threads, int) \
                or self.torch_threads < 0:
            raise ValueError(f"torch_threads must be an integer >= 0, got {self.torch_threads!r}")
        if self.device not in ("cpu", "cuda") and not self.device.startswith("cuda:"):
            raise ValueError(f"device must be cpu, cuda or cuda:N, got {self.device!r}")

    # -- the algorithm ----------------------------------------------------------------------
    @property
    def algorithm_class(self):
        """The `Algorithm` subclass of `algo`."""
        return get_algorithm(self.algo)

    @property
    def face(self) -> str:
        """The env view the algorithm trains on: "single", "vector" or "joint"."""
        return self.algorithm_class.face

    # -- conversions ------------------------------------------------------------------------
    def to_dict(self) -> dict:
        """Plain, nested: `{"algo": ..., "env": {...}, "algorithm": {...}, ...}`."""
        return {**{f.name: getattr(self, f.name) for f in dataclasses.fields(self)},
                "env": dataclasses.asdict(self.env), "algorithm": self.algorithm.to_dict()}

    def to_options(self) -> dict:
        """The flat options that `from_options` turns back into this config."""
        nested = self.to_dict()
        env = {k: v for k, v in nested.pop("env").items() if k not in NOT_TRAINING_OPTIONS}
        return {**nested.pop("algorithm"), **env, **nested}

    @classmethod
    def from_dict(cls, data: dict) -> "TrainConfig":
        """The config whose `to_dict()` is `data` (e.g. a run's `config.json`)."""
        data = dict(data)
        algo = data.get("algo", "dqn")
        env = ArmGraspConfig(**data.pop("env", {}))
        algorithm = get_algorithm(algo).config_class(**data.pop("algorithm", {}))
        return cls(**data, env=env, algorithm=algorithm)

    @classmethod
    def from_options(cls, **options) -> "TrainConfig":
        """A config from flat options: env keywords, the algorithm's and the run's own fields.

        Raises:
            ValueError: naming an option that is no training option, or that belongs to
                other algorithms than `algo`.
        """
        algo = options.get("algo", "dqn")
        algorithm_class = get_algorithm(algo)
        parts = {"env": {}, "algorithm": {}, "run": {}}
        owners = option_owners()
        for name, value in options.items():
            part = owner_part(name, algorithm_class, owners, algo)
            parts[part][name] = value
        return cls(**parts["run"], env=TRAINING_ENV.replace(**parts["env"]),
                   algorithm=algorithm_class.config_class(**parts["algorithm"]))

    def replace(self, **options) -> "TrainConfig":
        """A copy with flat `options` changed (validated again); see `from_options`."""
        return TrainConfig.from_options(**{**self.to_options(), **options})


def run_fields() -> tuple[str, ...]:
    """The flat option names that are the run's own fields."""
    return tuple(f.name for f in dataclasses.fields(TrainConfig)
                 if f.name not in ("env", "algorithm"))


def env_fields() -> tuple[str, ...]:
    """The env keywords that are training options."""
    return tuple(f.name for f in dataclasses.fields(ArmGraspConfig)
                 if f.name not in NOT_TRAINING_OPTIONS)


def option_owners() -> dict[str, tuple[str, ...]]:
    """Each algorithm option's name -> the algorithms that have it."""
    owners: dict[str, list[str]] = {}
    for name, algorithm_class in ALGORITHMS.items():
        for field in dataclasses.fields(algorithm_class.config_class):
            owners.setdefault(field.name, []).append(name)
    return {name: tuple(algos) for name, algos in owners.items()}


def owner_part(name: str, algorithm_class, owners: dict, algo: str) -> str:
    """Which part of the config the flat option `name` belongs to, for algorithm `algo`."""
    if name in run_fields():
        return "run"
    if name in env_fields():
        return "env"
    if name in {f.name for f in dataclasses.fields(algorithm_class.config_class)}:
        return "algorithm"
    if name in owners:
        raise ValueError(f"{name} is not an option of {algo!r} (it belongs to "
                         f"{', '.join(owners[name])})")
    raise ValueError(f"{name} is not a training option")


def options_of(algo: str) -> set[str]:
    """Every flat option name that a run of `algo` accepts."""
    fields = dataclasses.fields(get_algorithm(algo).config_class)
    return {*run_fields(), *env_fields(), *(f.name for f in fields)}


def shared_options_for(algo: str, options: dict) -> dict:
    """The part of `options` that applies to `algo`, for settings shared by several algorithms
    (a study budget sets the Q-learners' and the PPO learners' options side by side)."""
    accepted = options_of(algo)
    return {k: v for k, v in options.items() if k in accepted}

