"""The objects to fetch: loaded once per scene, then reused.

Loading a URDF costs milliseconds, so a scene keeps the bodies it has loaded in a bounded cache
(least recently used first out). A cached body that no episode needs is parked: made static
(mass 0) and moved far below the table, where it costs the physics nothing.
"""
from __future__ import annotations

from collections import OrderedDict

import numpy as np

PARK_Z_M = -20.0


class ObjectCache:
    """Bodies of object URDFs in one pybullet client, loaded on first use.

    Args:
        client: the scene's `BulletClient`.
        capacity: most bodies kept loaded at once (at least the number placed per episode).
    """

    def __init__(self, client, capacity: int):
        self._p = client
        self.capacity = int(capacity)
        self._bodies: OrderedDict[str, int] = OrderedDict()
        self._mass_kg: dict[int, float] = {}

    def load(self, urdf_paths: list[str]) -> list[int]:
        """Bodies for `urdf_paths`, loading (parked) any not cached and evicting the stalest."""
        if len(urdf_paths) > self.capacity:
            raise ValueError(f"{len(urdf_paths)} objects exceed the cache capacity {self.capacity}")
        for path in urdf_paths:
            if path in self._bodies:
                self._bodies.move_to_end(path)
            else:
                self._load(path)
        self._evict(keep=set(urdf_paths))
        return [self._bodies[path] for path in urdf_paths]

    def activate(self, bodies: list[int]) -> None:
        """Make parked `bodies` dynamic again (they stay where they were parked; place them)."""
        for body in bodies:
            self._p.changeDynamics(body, -1, mass=self._mass_kg[body])

    def bodies(self) -> tuple[int, ...]:
        """Ids of the bodies loaded now, in load order."""
        return tuple(sorted(self._bodies.values()))

    def park_all(self) -> None:
        """Park every cached body."""
        for body in self._bodies.values():
            self._park(body)

    def _load(self, path: str) -> None:
        body = self._p.loadURDF(path, basePosition=(0.0, 0.0, PARK_Z_M))
        self._mass_kg[body] = self._p.getDynamicsInfo(body, -1)[0]
        self._bodies[path] = body
        self._park(body)

    def _park(self, body: int) -> None:
        self._p.changeDynamics(body, -1, mass=0.0)
        self._p.resetBasePositionAndOrientation(body, (0.0, 0.0, PARK_Z_M - body), (0, 0, 0, 1))
        self._p.resetBaseVelocity(body, (0, 0, 0), (0, 0, 0))

    def _evict(self, keep: set[str]) -> None:
        while len(self._bodies) > self.capacity:
            path = next(p for p in self._bodies if p not in keep)
            body = self._bodies.pop(path)
            self._mass_kg.pop(body)
            self._p.removeBody(body)


def sample_tray_positions(rng: np.random.Generator, count: int, half_extent_m: np.ndarray,
                          centre_m: np.ndarray, min_gap_m: float) -> np.ndarray:
    """`count` xy positions (shape (count, 2), metres) uniform in a rectangle, `min_gap_m` apart.

    Rejection sampling; falls back to accepting overlap after 100 tries per object.
    """
    positions: list[np.ndarray] = []
    for _ in range(count):
        for _ in range(100):
            xy = centre_m + rng.uniform(-half_extent_m, half_extent_m)
            if all(np.linalg.norm(xy - other) >= min_gap_m for other in positions):
                break
        positions.append(xy)
    return np.array(positions).reshape(count, 2)
