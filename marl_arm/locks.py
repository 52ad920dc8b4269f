"""One owner per directory: an `fcntl.flock` on a lock file inside it.

A run directory (`marl-arm train`) or a study's job directory (`marl-arm bench`) is claimed by one
process at a time. The kernel drops the lock when the holder's file is closed, so a killed holder
frees it at once; the lock file stays (deleting it would race with a process opening it) and
holds a line naming its last holder, which a refused process reports.

Claims are counted per process: a process may claim a directory it holds again (a bench job
claims its directory, then the `Trainer` it runs claims the same one), and the lock is released
with the last claim.
"""

from __future__ import annotations

import fcntl
import os
import shlex
import socket
import sys
import time
import weakref

LOCK_NAME = "owner.lock"
_held: dict[str, list] = {}  # lock path -> [open file descriptor, claims], in this process


class DirectoryBusy(RuntimeError):
    """Another process holds the directory; the message names it."""


class Claim:
    """This process's hold on a directory; `release()` (or dropping the claim) gives it back."""

    def __init__(self, path: str):
        self.path = path
        self._release = weakref.finalize(self, _drop, path)

    def release(self) -> None:
        self._release()  # runs at most once, whether called or at garbage collection


def claim(directory: str | os.PathLike, wait: bool = False, name: str = LOCK_NAME) -> Claim:
    """Claim `directory` for this process. Held by another: `DirectoryBusy` naming the holder,
    or, with `wait`, block until it is free."""
    os.makedirs(directory, exist_ok=True)
    path = os.path.realpath(os.path.join(directory, name))
    if path in _held:
        _held[path][1] += 1
        return Claim(path)
    handle = os.open(path, os.O_RDWR | os.O_CREAT | os.O_CLOEXEC, 0o644)
    try:
        fcntl.flock(handle, fcntl.LOCK_EX | (0 if wait else fcntl.LOCK_NB))
    except BlockingIOError:
        holder = holder_of(path)
        os.close(handle)
        raise DirectoryBusy(f"{directory} is in use by {holder}") from None
    except BaseException:
        os.close(handle)
        raise
    os.ftruncate(handle, 0)
    os.pwrite(handle, _holder_line().encode("utf-8"), 0)
    _held[path] = [handle, 1]
    return Claim(path)


def is_held(path: str) -> bool | None:
    """Whether some process holds a flock on the lock file at `path`, read from the kernel's
    lock table (`/proc/locks`), so that asking takes no lock a claimant could trip over; None
    where that table is not there to read (not Linux)."""
    try:
        with open("/proc/locks") as stream:
            table = stream.read()
    except OSError:
        return None
    stat = os.stat(path)
    file_id = f"{os.major(stat.st_dev):02x}:{os.minor(stat.st_dev):02x}:{stat.st_ino}"
    return any(fields[1] == "FLOCK" and file_id in fields
               for fields in (line.split() for line in table.splitlines()) if len(fields) > 5)


def holder_of(path: str) -> str:
    """The holder line written in the lock file at `path` ("an unknown process" if empty)."""
    try:
        with open(path, encoding="utf-8") as stream:
            return stream.read().strip() or "an unknown process"
    except OSError:
        return "an unknown process"


def _holder_line() -> str:
    command = shlex.join([os.path.basename(sys.argv[0]), *sys.argv[1:]]) if sys.argv else "python"
    return (f"pid {os.getpid()} on {socket.gethostname()} ({command}), since "
            f"{time.strftime('%Y-%m-%d %H:%M:%S')}\n")


def _forget_in_child() -> None:
    """A forked child (a collector's worker) closes its copies of the lock files: the lock is
    shared by every copy, so otherwise it would outlive a killed holder for as long as the
    child lives."""
    for handle, _ in _held.values():
        os.close(handle)
    _held.clear()


os.register_at_fork(after_in_child=_forget_in_child)


def _drop(path: str) -> None:
    entry = _held.get(path)
    if entry is None:
        return
    entry[1] -= 1
    if entry[1] == 0:
        del _held[path]
        os.close(entry[0])  # closing the last descriptor releases the flock
