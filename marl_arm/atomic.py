"""Writing files so that a crash or a kill never leaves a half-written one: temp, then rename."""
from __future__ import annotations

import errno
import json
import math
import os
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import BinaryIO


class DiskFullError(OSError):
    """No space was left on the device while writing a file; the file there before is intact."""

    def __str__(self) -> str:
        return self.strerror


def write_atomic(path: str | os.PathLike, write: Callable[[BinaryIO], None],
                 keep_previous: str | os.PathLike | None = None) -> Path:
    """Write `path` through `write(stream)`: a temp file in the same folder, fsynced, renamed.

    The fsync before the rename matters: without it a power loss can leave the new name on an
    empty file. With `keep_previous`, the file at `path` is first renamed to that name, so the
    folder always holds a complete file under one of the two names. On any error (ENOSPC is
    raised as `DiskFullError`) the temp file is removed and the files there before are intact.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    handle, temp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(handle, "wb") as stream:
            write(stream)
            stream.flush()
            os.fsync(stream.fileno())
        if keep_previous is not None and path.exists():
            os.replace(path, keep_previous)
        os.replace(temp, path)
        _fsync_folder(path.parent)
    except OSError as error:
        if error.errno in (errno.ENOSPC, errno.EDQUOT) and not isinstance(error, DiskFullError):
            message = f"no space left on the device while writing {path}; the files there " \
                      f"before are intact"
            raise DiskFullError(error.errno, message) from error
        raise
    finally:
        if os.path.exists(temp):
            os.unlink(temp)
    return path


def _fsync_folder(folder: Path) -> None:
    """Make the renames durable too (a folder's entries are flushed by fsyncing the folder)."""
    handle = os.open(folder, os.O_RDONLY | os.O_DIRECTORY)
    try:
        os.fsync(handle)
    finally:
        os.close(handle)


def write_text_atomic(path: str | os.PathLike, text: str) -> Path:
    """Write `text` (UTF-8) to `path` atomically (see `write_atomic`)."""
    return write_atomic(path, lambda stream: stream.write(text.encode("utf-8")))


def write_json_atomic(path: str | os.PathLike, data) -> Path:
    """Write `data` as indented JSON to `path`, atomically; NaN and infinities become `null`
    (JSON has no such numbers, and strict readers refuse Python's `NaN`)."""
    text = json.dumps(json_safe(data), indent=2, sort_keys=True, allow_nan=False)
    return write_text_atomic(path, text + "\n")


def write_record(folder: str | os.PathLike, name: str, record: dict, text: str) -> Path:
    """A benchmark's figures: `record` as `<folder>/<name>.json` and its markdown `text` beside
    it as `<name>.md`, each atomically (the folder made if missing); returns the JSON's path."""
    write_text_atomic(Path(folder) / f"{name}.md", text)
    return write_json_atomic(Path(folder) / f"{name}.json", record)


def json_safe(data):
    """`data` with every non-finite float (in dicts, lists and tuples) replaced by None."""
    if isinstance(data, float):
        return data if math.isfinite(data) else None
    if isinstance(data, dict):
        return {key: json_safe(value) for key, value in data.items()}
    if isinstance(data, (list, tuple)):
        return [json_safe(value) for value in data]
    return data
