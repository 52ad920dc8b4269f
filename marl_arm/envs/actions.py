"""Checking the actions users send, with errors that name the agent and what was expected."""
from __future__ import annotations

import numbers

import numpy as np


class EpisodeOverError(ValueError):
    """`step` was called after the episode ended, before `reset`."""


def check_agent_keys(actions, agents: list[str]) -> None:
    """Raise unless `actions` is a dict with exactly one entry per live agent."""
    if not isinstance(actions, dict):
        raise TypeError(f"actions must be a dict from agent name to action, got "
                        f"{type(actions).__name__}")
    unknown = [a for a in actions if a not in agents]
    if unknown:
        raise ValueError(f"unknown agent(s) {unknown}; the agents are {agents}")
    missing = [a for a in agents if a not in actions]
    if missing:
        raise ValueError(f"missing action(s) for agent(s) {missing}")


def discrete_choice(agent: str, action, actions_per_joint: int) -> int:
    """The choice in `0 .. n-1` that `action` holds (an int, numpy integer or 1-element array)."""
    value = action
    if isinstance(value, np.ndarray):
        if value.size != 1:
            raise ValueError(f"action of {agent} must be a single integer, got an array of shape "
                             f"{value.shape}")
        if not np.issubdtype(value.dtype, np.integer):
            raise TypeError(f"action of {agent} must have an integer dtype, got {value.dtype}")
        value = value.reshape(()).item()
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Integral):
        raise TypeError(f"action of {agent} must be an integer in [0, {actions_per_joint - 1}], "
                        f"got {action!r} of type {type(action).__name__}")
    if not 0 <= value < actions_per_joint:
        raise ValueError(f"action of {agent} must be in [0, {actions_per_joint - 1}], got {value}")
    return int(value)


def continuous_value(agent: str, action) -> float:
    """The value in [-1, 1] that `action` holds (a float or a float array of shape (1,))."""
    if isinstance(action, (bool, np.bool_)):
        raise TypeError(f"action of {agent} must be a float array of shape (1,), got a bool")
    try:
        value = np.asarray(action, dtype=np.float64)
    except (TypeError, ValueError) as error:
        raise TypeError(f"action of {agent} must be a float array of shape (1,), got "
                        f"{action!r}") from error
    if value.shape not in ((), (1,)):
        raise ValueError(f"action of {agent} must have shape (1,), got {value.shape}")
    value = float(value.reshape(()))
    if not np.isfinite(value):
        raise ValueError(f"action of {agent} must be finite, got {value}")
    if not -1.0 <= value <= 1.0:
        raise ValueError(f"action of {agent} must be in [-1, 1], got {value}")
    return value
