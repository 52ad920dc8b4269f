"""TorchRL trainers: one module per algorithm (`algorithms/`), one generic training loop."""
from marl_arm.trainers.algorithms import ALGORITHMS, register_algorithm
from marl_arm.trainers.config import TrainConfig
from marl_arm.trainers.trainer import Trainer, load_trained

__all__ = ["ALGORITHMS", "TrainConfig", "Trainer", "load_trained", "register_algorithm"]
