"""The pybullet client every scene talks through."""
from __future__ import annotations

from pybullet_utils.bullet_client import BulletClient


class Client(BulletClient):
    """pybullet_utils' `BulletClient` with each pybullet function bound to this client once,
    at its first use, where `BulletClient.__getattr__` binds it anew at every call (about
    1.7 us a call; an env step makes about 24). `disconnect` is left unbound: looking it up
    marks the client disconnected, and drops the bound functions (pybullet reuses a freed
    client id, so one kept would drive whatever client took it next)."""

    def __getattr__(self, name: str):
        attribute = super().__getattr__(name)
        bound = self.__dict__.setdefault("_bound", set())
        if name == "disconnect":
            for bound_name in bound:
                del self.__dict__[bound_name]
            bound.clear()
        else:
            self.__dict__[name] = attribute
            bound.add(name)
        return attribute
