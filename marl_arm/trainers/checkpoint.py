"""Checkpoints that run nothing when read, and survive a crash, a corrupt file or a full disk.

A checkpoint holds the modules' and optimizer's state dicts, the run's counters, every RNG
(python, numpy, torch) and, when replay is on, the replay buffer's filled rows
(`buffer_state`). It is written as
tensors and plain containers only (numbers, strings, bytes, None, lists, tuples, dicts) and read
with `torch.load(weights_only=True)`, so a crafted file cannot execute code: the few values
that are not plain (numpy's RNG array, a prioritized sampler's segment trees, the TensorDicts a
prefetching buffer holds) are stored as tagged dicts of tensors and rebuilt from a closed list
of types.

A run directory keeps `checkpoint.pt` and the one before it, `checkpoint.previous.pt`, each
written atomically with an fsync (`marl_arm.atomic.write_atomic`). A resumed run whose newest
checkpoint cannot be read says so in one line and starts from the older one.
"""

from __future__ import annotations

import os
import random
import re
import sys
from collections import OrderedDict
from pathlib import Path

import numpy as np
import torch
from tensordict import TensorDict, TensorDictBase

from marl_arm.atomic import write_atomic

CHECKPOINT_NAME = "checkpoint.pt"
PREVIOUS_NAME = "checkpoint.previous.pt"
FORMAT = "marl-arm-checkpoint/1"
_TAG = "__marl_arm_plain__"  # marks a dict that stands for a value that is not plain
# values torch's weights_only reader accepts as they are (torch.Size before the tuples)
_LEAVES = (type(None), bool, int, float, str, bytes, torch.Size, torch.device)


class CheckpointError(ValueError):
    """A checkpoint that cannot be read or holds something other than tensors and containers."""


def rng_state() -> dict:
    return {"python": random.getstate(), "numpy": np.random.get_state(),
            "torch": torch.get_rng_state()}


def set_rng_state(state: dict) -> None:
    random.setstate(state["python"])
    np.random.set_state(state["numpy"])
    torch.set_rng_state(state["torch"])


# -- plain containers ---------------------------------------------------------------------
def _segment_tree_types() -> dict:
    import torchrl._torchrl as native

    return {name: getattr(native, name) for name in
            ("SumSegmentTreeFp32", "SumSegmentTreeFp64", "MinSegmentTreeFp32",
             "MinSegmentTreeFp64")}


def to_plain(value, where: str = "payload"):
    """`value` as tensors and plain containers; `TypeError` naming `where` for anything else."""
    if isinstance(value, np.generic):  # before the leaves: np.float64 is a float subclass
        return value.item()
    if isinstance(value, _LEAVES):
        return value
    if isinstance(value, torch.Tensor):
        # a subclass (e.g. a memory-mapped tensor) would be saved with its class's name
        return value if type(value) in (torch.Tensor, torch.nn.Parameter) else \
            value.as_subclass(torch.Tensor)
    if isinstance(value, TensorDictBase):  # e.g. the samples a prefetching buffer holds
        return {_TAG: "tensordict", "batch_size": value.batch_size,
                "items": {key: to_plain(item, f"{where}[{key!r}]")
                          for key, item in value.items()}}
    if isinstance(value, np.ndarray):
        return {_TAG: "ndarray", "dtype": value.dtype.str,
                "data": torch.from_numpy(np.ascontiguousarray(value).copy())}
    if isinstance(value, dict):
        items = ((key, to_plain(item, f"{where}[{key!r}]")) for key, item in value.items())
        return _with_metadata(OrderedDict(items), value) if isinstance(value, OrderedDict) \
            else dict(items)
    if isinstance(value, (list, tuple)):
        items = [to_plain(item, f"{where}[{k}]") for k, item in enumerate(value)]
        return items if isinstance(value, list) else tuple(items)
    if isinstance(value, tuple(_segment_tree_types().values())):
        # pybind11 pickles a segment tree as its leaf values; the inner nodes follow from them
        return {_TAG: "segment_tree", "type": type(value).__name__,
                "leaves": torch.from_numpy(value.__getstate__()[0].copy())}
    raise TypeError(f"cannot checkpoint {where}: a {type(value).__qualname__} is neither a "
                    f"tensor nor a plain container")


def from_plain(value):
    """Inverse of `to_plain`."""
    if isinstance(value, dict) and _TAG in value:
        return _rebuild(value)
    if isinstance(value, dict):
        items = ((key, from_plain(item)) for key, item in value.items())
        return _with_metadata(OrderedDict(items), value) if isinstance(value, OrderedDict) \
            else dict(items)
    if isinstance(value, (list, tuple)):
        items = [from_plain(item) for item in value]
        return items if isinstance(value, list) else tuple(items)
    return value


def _with_metadata(copy: OrderedDict, original: OrderedDict) -> OrderedDict:
    """`copy` with the `_metadata` of `original`: a state dict keeps its layout there (module
    versions, a replay buffer storage's batch sizes), and weights_only reads it back."""
    if hasattr(original, "_metadata"):
        copy._metadata = to_plain(original._metadata, "_metadata")
    return copy


def _rebuild(tagged: dict):
    kind = tagged[_TAG]
    if kind == "ndarray":
        return tagged["data"].numpy().astype(np.dtype(tagged["dtype"]), copy=True)
    if kind == "tensordict":
        return TensorDict({key: from_plain(item) for key, item in tagged["items"].items()},
                          batch_size=tagged["batch_size"])
    if kind == "segment_tree":
        tree_type = _segment_tree_types()[tagged["type"]]
        tree = tree_type.__new__(tree_type)
        tree.__setstate__((tagged["leaves"].numpy().copy(),))
        return tree
    raise ValueError(f"unknown tagged value {kind!r}")


# -- replay buffers -----------------------------------------------------------------------
def buffer_state(buffer) -> dict:
    """`buffer.state_dict()` with its storage cut to the rows it holds.

    A lazy storage is allocated at full capacity on its first write, so its state dict holds
    `buffer_size` rows however few are filled: 100,000 rows in every checkpoint of a run that
    has seen 5,000 frames (the joints study's run directories reached 20 GB).
    """
    state = buffer.state_dict()
    storage = state["_storage"]
    if isinstance(storage.get("_storage"), (dict, torch.Tensor)):
        # a copy, not a view: torch.save writes a view's whole underlying storage
        storage["_storage"] = _map_rows(storage["_storage"],
                                        lambda t: t[:storage["_len"]].clone())
    return state


def load_buffer_state(buffer, state: dict) -> None:
    """Inverse of `buffer_state`: the rows back in a storage of the buffer's capacity."""
    storage = state["_storage"]
    capacity = buffer._storage.max_size
    if isinstance(storage.get("_storage"), (dict, torch.Tensor)):
        storage["_storage"] = _map_rows(storage["_storage"],
                                        lambda t: _padded(t, capacity))
    buffer.load_state_dict(state)


def _padded(rows: torch.Tensor, capacity: int) -> torch.Tensor:
    full = torch.zeros((capacity, *rows.shape[1:]), dtype=rows.dtype)
    full[:len(rows)] = rows
    return full


def _map_rows(value, function):
    """`function` applied to every tensor of a (nested) storage state dict."""
    if isinstance(value, torch.Tensor):
        return function(value)
    items = ((key, _map_rows(item, function)) for key, item in value.items())
    return _with_metadata(OrderedDict(items), value) if isinstance(value, OrderedDict) \
        else dict(items)


# -- files --------------------------------------------------------------------------------
def has_checkpoint(run_dir: str | os.PathLike) -> bool:
    """Whether `run_dir` holds a checkpoint (the newest, or only the older one after a crash)."""
    return any((Path(run_dir) / name).exists() for name in (CHECKPOINT_NAME, PREVIOUS_NAME))


def save_checkpoint(run_dir: str | os.PathLike, payload: dict) -> Path:
    """Write `payload` to `run_dir/checkpoint.pt`, keeping the one before as
    `checkpoint.previous.pt`; both are complete files whenever the process stops."""
    plain = {"format": FORMAT, **to_plain(payload)}
    path = Path(run_dir) / CHECKPOINT_NAME
    return write_atomic(path, lambda stream: torch.save(plain, stream),
                        keep_previous=path.with_name(PREVIOUS_NAME))


def load_checkpoint(path: str | os.PathLike) -> dict:
    """Read a checkpoint file (or the newest one of a run directory); `CheckpointError` with
    the path and the reason, in one line, if it cannot be read."""
    path = Path(path)
    if path.is_dir():
        path = path / CHECKPOINT_NAME
    if not path.exists():
        raise FileNotFoundError(f"no checkpoint at {path}")
    try:
        payload = torch.load(path, weights_only=True)
    except Exception as error:  # torch reports a bad file with many exception types
        raise CheckpointError(f"{path}: unreadable checkpoint ({_reason(error)})") from None
    if not isinstance(payload, dict) or payload.get("format") != FORMAT:
        raise CheckpointError(f"{path}: not a {FORMAT} checkpoint")
    try:
        return from_plain({k: v for k, v in payload.items() if k != "format"})
    except (KeyError, ValueError, TypeError, RuntimeError) as error:
        raise CheckpointError(f"{path}: unreadable checkpoint ({error})") from None


def load_resumable(run_dir: str | os.PathLike) -> dict:
    """The newest readable checkpoint of `run_dir`: `checkpoint.pt`, else the older one (saying
    why on stderr, in one line); `CheckpointError` when neither can be read."""
    reasons = []
    for name in (CHECKPOINT_NAME, PREVIOUS_NAME):
        path = Path(run_dir) / name
        try:
            payload = load_checkpoint(path)
        except (FileNotFoundError, CheckpointError) as error:
            reasons.append(str(error))
            continue
        if reasons:
            print(f"marl-arm: {reasons[0]}; resuming from the older {path}", file=sys.stderr)
        return payload
    raise CheckpointError(f"no readable checkpoint in {run_dir}: {'; '.join(reasons)}")


def _reason(error: Exception) -> str:
    """One line saying why torch could not read a file (its messages go on with advice)."""
    text = " ".join(str(error).split())
    refused = re.search(r"GLOBAL ([\w.]+)", text)
    if refused:
        return (f"it holds {refused.group(1)}, which is neither a tensor nor a plain container; "
                f"refused, nothing in it was run")
    unpickler = re.search(r"WeightsUnpickler error: (.*?)(?: Check the documentation|$)", text)
    detail = unpickler.group(1) if unpickler else text.split(". ")[0]
    return f"truncated, corrupt or not a checkpoint: {type(error).__name__}: {detail}"
