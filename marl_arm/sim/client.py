"""The pybullet client every scene talks through."""
from __future__ import annotations

from pybullet_utils.bullet_client import BulletClient


class Client(BulletClient):
    """pybullet_utils' `BulletClient` with each pybullet function bound to this client once,
    at its first use, where `BulletClient.__getattr__` binds it anew at every call (about
    1.7 us a call; an env step makes about 24). `disconnect` is left unbound: looking it up
    marks the client disconnected."""

    def __getattr__(self, name: str):
        attribute = super().__getattr__(name)
        if name != "disconnect":
            self.__dict__[name] = attribute
        return attribute
