"""Checkpoints written atomically: a temp file in the run directory, then `os.replace`.

A checkpoint holds the modules' and optimizer's state dicts, the run's counters, every RNG
(python, numpy, torch) and, when replay is on, the replay buffer's contents.
"""
from __future__ import annotations

import os
import random
import tempfile
from pathlib import Path

import numpy as np
import torch

CHECKPOINT_NAME = "checkpoint.pt"


def rng_state() -> dict:
    return {"python": random.getstate(), "numpy": np.random.get_state(),
            "torch": torch.get_rng_state()}


def set_rng_state(state: dict) -> None:
    random.setstate(state["python"])
    np.random.set_state(state["numpy"])
    torch.set_rng_state(state["torch"])


def save_checkpoint(run_dir: str | os.PathLike, payload: dict) -> Path:
    """Write `payload` (torch-serialisable) to `run_dir/checkpoint.pt` atomically."""
    run_dir = Path(run_dir)
    run_dir.mkdir(parents=True, exist_ok=True)
    handle, temp = tempfile.mkstemp(dir=run_dir, prefix=".checkpoint.", suffix=".tmp")
    os.close(handle)
    try:
        torch.save(payload, temp)
        os.replace(temp, run_dir / CHECKPOINT_NAME)
    except BaseException:
        if os.path.exists(temp):
            os.unlink(temp)
        raise
    return run_dir / CHECKPOINT_NAME


def load_checkpoint(path: str | os.PathLike) -> dict:
    """Read a checkpoint file (or the one inside a run directory)."""
    path = Path(path)
    if path.is_dir():
        path = path / CHECKPOINT_NAME
    if not path.exists():
        raise FileNotFoundError(f"no checkpoint at {path}")
    return torch.load(path, weights_only=False)
