"""The `marl-arm train` options, generated from the training config's three parts.

One `--option` per field: the run's own (`TrainConfig`), the task's (`ArmGraspConfig`, with the
training defaults of `TRAINING_ENV`) and every registered algorithm's (grouped by algorithm, each
help line naming the algorithms that have it). Only the options a user types reach
`TrainConfig.from_options`, so an option of another algorithm is refused there by name instead
of being ignored.
"""
from __future__ import annotations

import argparse
import dataclasses

from marl_arm.trainers.algorithms import ALGORITHMS
from marl_arm.trainers.config import NOT_TRAINING_OPTIONS, TRAINING_ENV, TrainConfig


def add_train_options(parser: argparse.ArgumentParser) -> None:
    """Add every training option to `parser`; unset options stay out of the namespace."""
    run = parser.add_argument_group("run")
    for field in dataclasses.fields(TrainConfig):
        if field.name == "algo":
            run.add_argument("--algo", default=argparse.SUPPRESS,
                             help=f"one of {', '.join(ALGORITHMS)} (default: {field.default})")
        elif field.name not in ("env", "algorithm"):
            _add(run, field, field.default, field.metadata.get("help", ""))
    task = parser.add_argument_group("task (the env's keywords)")
    for field in dataclasses.fields(TRAINING_ENV):
        if field.name not in NOT_TRAINING_OPTIONS:
            _add(task, field, getattr(TRAINING_ENV, field.name), _env_help(field.name))
    seen: set[str] = set()
    for name, algorithm in ALGORITHMS.items():
        fields = [f for f in dataclasses.fields(algorithm.config_class) if f.name not in seen]
        if not fields:
            continue
        group = parser.add_argument_group(f"{name} (and the algorithms that share its options)")
        for field in fields:
            owners = [n for n, a in ALGORITHMS.items()
                      if field.name in {f.name for f in dataclasses.fields(a.config_class)}]
            _add(group, field, field.default,
                 f"{field.metadata.get('help', '')} [{', '.join(owners)}]")
            seen.add(field.name)


def _add(group, field: dataclasses.Field, default, help_text: str) -> None:
    flag = "--" + field.name.replace("_", "-")
    help_text = f"{help_text} (default: {default})"
    if isinstance(default, bool):
        group.add_argument(flag, dest=field.name, action=argparse.BooleanOptionalAction,
                           default=argparse.SUPPRESS, help=help_text)
    else:
        group.add_argument(flag, dest=field.name, type=type(default),
                           default=argparse.SUPPRESS, help=help_text)


def _env_help(name: str) -> str:
    """The field's line of `ArmGraspConfig`'s docstring (`name: text...`)."""
    doc = (type(TRAINING_ENV).__doc__ or "").splitlines()
    for k, line in enumerate(doc):
        if line.strip().startswith(f"{name}:"):
            text = [line.strip()[len(name) + 1:].strip()]
            for follow in doc[k + 1:]:
                if not follow.startswith(" " * 12):
                    break
                text.append(follow.strip())
            return " ".join(text)
    return "see ArmGraspConfig"


def given_options(args: argparse.Namespace, exclude: tuple[str, ...] = ()) -> dict:
    """The training options the user typed (the namespace holds nothing else of them)."""
    skip = {"command", "run", "argv", *exclude}
    return {k: v for k, v in vars(args).items() if k not in skip}
