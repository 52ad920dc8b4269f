"""The configuration of a training run: one frozen dataclass, validated before any work starts.

The `marl-arm train` options are generated from its fields (their `help` metadata), and the same
object is saved as `config.json` in the run directory.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

from marl_arm.envs.config import ArmGraspConfig
from marl_arm.models.encoders import CNN_MIN_IMAGE_SIZE, ENCODERS, IMAGE_ENCODERS


@dataclass(frozen=True)
class AlgorithmSpec:
    """What an algorithm is: its family, the face of the env it trains on, its mixer or critic."""

    family: str            # "value" (Q-learning) or "policy" (PPO)
    face: str              # "single" (Discrete(n**m)), "vector" (MultiDiscrete / Box), "joint"
    mixer: str | None = None
    centralised_critic: bool = False


ALGORITHMS = {
    "dqn": AlgorithmSpec("value", "single"),
    "ppo": AlgorithmSpec("policy", "vector"),
    "iql": AlgorithmSpec("value", "joint"),
    "vdn": AlgorithmSpec("value", "joint", mixer="vdn"),
    "qmix": AlgorithmSpec("value", "joint", mixer="qmix"),
    "ippo": AlgorithmSpec("policy", "joint"),
    "mappo": AlgorithmSpec("policy", "joint", centralised_critic=True),
}


def _opt(default, help: str):
    return field(default=default, metadata={"help": help})


@dataclass(frozen=True)
class TrainConfig:
    """Everything a training run needs; see each field's help."""

    algo: str = _opt("dqn", "dqn, ppo, iql, vdn, qmix, ippo or mappo")
    model: str = _opt("mlp", "mlp (state), cnn, resnet18, resnet34 or resnet50 (pixels)")
    obs_type: str = _opt("state", "state or pixels")
    object_set: str = _opt("cube", "train, test or cube")
    num_joints: int = _opt(3, "agents, one per joint (2..7)")
    actions_per_joint: int = _opt(3, "discrete increments per joint (odd)")
    delta: float = _opt(0.03, "largest joint-target increment per step, rad")
    continuous: bool = _opt(False, "continuous per-joint actions (ppo, ippo, mappo)")
    reward_mode: str = _opt("shaped", "sparse or shaped")
    shaping_scale: float = _opt(5.0, "shaped mode: reward per metre of approach to the object")
    max_cycles: int = _opt(50, "steps before an episode is truncated")
    image_size: int = _opt(64, "pixel observation size")
    frames: int = _opt(60_000, "environment steps to train for")
    frames_per_batch: int = _opt(200, "steps collected between updates")
    seed: int = _opt(0, "seed of training (episodes, networks, sampling)")
    workers: int = _opt(1, "collector processes (1: in this process)")
    async_collection: bool = _opt(False, "with workers > 1, collect asynchronously")
    replay: bool = _opt(True, "learn from a replay buffer (off: the freshest batch only)")
    prioritized: bool = _opt(False, "prioritized replay")
    buffer_size: int = _opt(100_000, "replay capacity, transitions")
    memmap: bool = _opt(False, "keep the replay buffer in memory-mapped files")
    prefetch: int = _opt(0, "replay sampling threads (0: sample in the learner)")
    batch_size: int = _opt(128, "minibatch size")
    updates_per_batch: int = _opt(25, "gradient steps per collected batch (value-based)")
    lr: float = _opt(3e-4, "Adam learning rate")
    gamma: float = _opt(0.95, "discount")
    double_dqn: bool = _opt(True, "double Q-learning targets (dqn, iql, vdn, qmix)")
    tau: float = _opt(0.005, "soft target-network update rate")
    target_update_period: int = _opt(250, "hard target-network copy every N updates (0: soft)")
    huber: bool = _opt(True, "Huber (smooth L1) TD loss instead of squared error")
    eps_start: float = _opt(1.0, "initial epsilon of epsilon-greedy")
    eps_end: float = _opt(0.05, "final epsilon")
    eps_fraction: float = _opt(0.3, "share of frames over which epsilon anneals")
    ppo_epochs: int = _opt(4, "PPO epochs per batch")
    clip_epsilon: float = _opt(0.2, "PPO clipping")
    entropy_coef: float = _opt(0.01, "PPO entropy bonus")
    gae_lambda: float = _opt(0.95, "GAE lambda")
    share_params: bool = _opt(True, "joint-as-agent: one network for all joints (with ids)")
    eval_every: int = _opt(10_000, "frames between evaluations (and checkpoints)")
    eval_episodes: int = _opt(20, "episodes per evaluation, on seeds disjoint from training")
    eval_seed: int = _opt(1_000_000, "seed of the first evaluation episode")
    out: str = _opt("runs/latest", "run directory")
    device: str = _opt("cpu", "cpu or cuda")

    def __post_init__(self):
        if self.algo not in ALGORITHMS:
            raise ValueError(f"algo must be one of {tuple(ALGORITHMS)}, got {self.algo!r}")
        if self.model not in ENCODERS:
            raise ValueError(f"model must be one of {ENCODERS}, got {self.model!r}")
        if (self.obs_type == "pixels") != (self.model in IMAGE_ENCODERS):
            raise ValueError(f"model {self.model!r} does not fit obs_type {self.obs_type!r}: "
                             f"use mlp for state, one of {IMAGE_ENCODERS} for pixels")
        if self.model == "cnn" and self.image_size < CNN_MIN_IMAGE_SIZE:
            raise ValueError(f"image_size must be at least {CNN_MIN_IMAGE_SIZE} for the cnn "
                             f"(three strided convolutions), got {self.image_size}")
        if self.continuous and self.spec.family != "policy":
            raise ValueError(f"continuous actions need ppo, ippo or mappo, not {self.algo!r}")
        for name in ("frames", "frames_per_batch", "workers", "buffer_size", "batch_size",
                     "updates_per_batch", "ppo_epochs", "eval_every", "eval_episodes"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise ValueError(f"{name} must be a positive integer, got {value!r}")
        if isinstance(self.target_update_period, bool) or self.target_update_period < 0:
            raise ValueError(f"target_update_period must be >= 0, got "
                             f"{self.target_update_period}")
        if not 0 <= self.seed < 1000:
            raise ValueError(f"seed must be in [0, 999] (training episodes are seeded "
                             f"seed * 1000 + worker), got {self.seed}")
        if self.eval_seed < 1_000_000:
            raise ValueError(f"eval_seed must be at least 1000000, above every training seed, "
                             f"got {self.eval_seed}")
        if self.prefetch < 0:
            raise ValueError(f"prefetch must be >= 0, got {self.prefetch}")
        for name, allow_zero in (("lr", False), ("gamma", False), ("tau", False),
                                 ("eps_start", True), ("eps_end", True), ("eps_fraction", False),
                                 ("clip_epsilon", False), ("entropy_coef", True),
                                 ("gae_lambda", False)):
            value = getattr(self, name)
            if not (0.0 <= value <= 1.0) or (value == 0.0 and not allow_zero):
                interval = "[0, 1]" if allow_zero else "(0, 1]"
                raise ValueError(f"{name} must be in {interval}, got {value}")
        if self.device not in ("cpu", "cuda") and not self.device.startswith("cuda:"):
            raise ValueError(f"device must be cpu, cuda or cuda:N, got {self.device!r}")
        if self.frames_per_batch > self.frames:
            raise ValueError(f"frames_per_batch ({self.frames_per_batch}) exceeds frames "
                             f"({self.frames})")
        segments = -(-self.frames // min(self.eval_every, self.frames))
        if segments * self.workers > 1000:
            raise ValueError(f"frames / eval_every * workers must be at most 1000 (each segment "
                             f"between checkpoints seeds its workers afresh within the run's "
                             f"1000 training seeds), got {segments} segments x {self.workers}")
        self.env_config()  # validates the env keywords

    @property
    def spec(self) -> AlgorithmSpec:
        return ALGORITHMS[self.algo]

    def env_kwargs(self) -> dict:
        """The arm-grasp keywords of this run."""
        return {"num_joints": self.num_joints, "actions_per_joint": self.actions_per_joint,
                "delta": self.delta, "continuous": self.continuous, "obs_type": self.obs_type,
                "image_size": self.image_size, "object_set": self.object_set,
                "max_cycles": self.max_cycles, "reward_mode": self.reward_mode,
                "shaping_scale": self.shaping_scale}

    def env_config(self) -> ArmGraspConfig:
        return ArmGraspConfig(**self.env_kwargs())

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)

    def replace(self, **changes) -> "TrainConfig":
        return dataclasses.replace(self, **changes)
