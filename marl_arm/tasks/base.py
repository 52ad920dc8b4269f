"""The task interface: where the objects go, when the grasp starts, what it pays, what succeeds.

A task acts on an `ArmScene` (`marl_arm.sim.scene`) and knows nothing of agents; the env calls
it once per reset and once per step. Rewards are the team reward, unitless.
"""
from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np


class Task(ABC):
    """One task over the arm scene."""

    @abstractmethod
    def reset(self, scene, rng: np.random.Generator) -> None:
        """Start an episode of `scene`: choose and place its objects with `rng`."""

    @abstractmethod
    def potential(self, scene) -> float:
        """The shaping potential of the scene now (0 when the task does not shape)."""

    @abstractmethod
    def step_reward(self, previous_potential: float, potential: float) -> float:
        """The reward of a step that moved the potential from `previous_potential` to
        `potential`, before any grasp."""

    @abstractmethod
    def should_trigger(self, scene) -> bool:
        """True when the automatic grasp starts now."""

    @property
    @abstractmethod
    def lift_goal_m(self) -> float:
        """The lift (metres) past which neither `lift_reward` nor `is_success` changes: the
        automatic grasp stops lifting a held object there."""

    @abstractmethod
    def lift_reward(self, lift_m: float) -> float:
        """The reward of a grasp that lifted the highest object by `lift_m` metres."""

    @abstractmethod
    def is_success(self, lift_m: float) -> bool:
        """Whether a grasp that lifted the highest object by `lift_m` metres succeeded."""
