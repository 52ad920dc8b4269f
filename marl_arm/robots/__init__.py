"""The robot layer: each arm one file, a `Robot` description; `ROBOTS` names them.

Adding an arm is one module here (a `Robot` subclass) and one entry of `ROBOTS`; the `robot`
keyword of every face then takes its name.
"""
from marl_arm.robots.base import Robot
from marl_arm.robots.kuka import Kuka
from marl_arm.robots.panda import Panda

ROBOTS: dict[str, type[Robot]] = {"kuka": Kuka, "panda": Panda}

__all__ = ["ROBOTS", "Robot"]
