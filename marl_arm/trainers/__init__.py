"""TorchRL trainers: Q-learning (dqn, iql, vdn, qmix) and PPO (ppo, ippo, mappo) families."""
from marl_arm.trainers.config import ALGORITHMS, TrainConfig
from marl_arm.trainers.trainer import Trainer, load_trained

__all__ = ["ALGORITHMS", "TrainConfig", "Trainer", "load_trained"]
