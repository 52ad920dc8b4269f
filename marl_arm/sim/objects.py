"""The objects to fetch: loaded on first use, kept in a small cache, parked between episodes.

Loading a URDF costs milliseconds, so a scene keeps its `capacity` most recently used bodies
(a loaded body holds about 200 kB). pybullet does not give back all the memory of a removed body
(about 70 kB a load/remove cycle, measured), so `loads` counts the loads for the scene to rebuild
its client after a bounded number (see `ArmScene`). A parked body is static (mass 0), far below
the table and invisible: TinyRenderer draws every visible mesh, in view or not, so a visible
parked body would cost render time.
"""
from __future__ import annotations

from collections import OrderedDict

PARK_Z_M = -20.0
INVISIBLE_RGBA = (0.0, 0.0, 0.0, 0.0)


class ObjectCache:
    """Bodies of object URDFs in one pybullet client, loaded on first use.

    Args:
        client: the scene's `marl_arm.sim.client.Client`.
        capacity: most bodies kept loaded (at least the objects placed per episode).
        rgba: colour given to every loaded body, or None to keep the URDF's.
    """

    def __init__(self, client, capacity: int, rgba: tuple | None = None):
        self._p = client
        self.capacity = int(capacity)
        self._colour = rgba
        self.loads = 0
        self._bodies: OrderedDict[tuple[str, int], int] = OrderedDict()  # (path, copy) -> body
        self._mass_kg: dict[int, float] = {}
        self._rgba: dict[int, list[tuple[int, tuple]]] = {}
        self._active: set[int] = set()

    def load(self, urdf_paths: list[str]) -> list[int]:
        """Bodies for `urdf_paths`, loading (parked) any not cached, evicting the stalest. A
        path named twice gets two bodies (two of the same object in the tray): a body is
        cached by its path and its copy, the how-manieth time the request names the path."""
        if len(urdf_paths) > self.capacity:
            raise ValueError(f"{len(urdf_paths)} objects exceed the cache capacity {self.capacity}")
        keys = [(path, urdf_paths[:i].count(path)) for i, path in enumerate(urdf_paths)]
        for key in keys:
            if key in self._bodies:
                self._bodies.move_to_end(key)
            else:
                self._load(key)
        wanted = set(keys)
        while len(self._bodies) > self.capacity:
            stale = next(key for key in self._bodies if key not in wanted)
            body = self._bodies.pop(stale)
            self._mass_kg.pop(body), self._rgba.pop(body)
            self._p.removeBody(body)
        return [self._bodies[key] for key in keys]

    def activate(self, bodies: list[int]) -> None:
        """Park the bodies of the last episode, and make `bodies` dynamic and visible again.

        The activated bodies stay where they were parked: place them next.
        """
        for body in self._active - set(bodies):
            if body in self._mass_kg:
                self._park(body)
        self._active = set(bodies)
        for body in bodies:
            self._p.changeDynamics(body, -1, mass=self._mass_kg[body])
            for link, rgba in self._rgba[body]:
                self._p.changeVisualShape(body, link, rgbaColor=rgba)

    def bodies(self) -> tuple[int, ...]:
        """Ids of the bodies loaded now, ascending."""
        return tuple(sorted(self._bodies.values()))

    def park_all(self) -> None:
        """Park every loaded body."""
        for body in self._bodies.values():
            self._park(body)

    def _load(self, key: tuple[str, int]) -> None:
        body = self._p.loadURDF(key[0], basePosition=(0.0, 0.0, PARK_Z_M))
        self._mass_kg[body] = self._p.getDynamicsInfo(body, -1)[0]
        self._rgba[body] = [(shape[1], self._colour or shape[7])
                            for shape in self._p.getVisualShapeData(body)]
        self._bodies[key] = body
        self.loads += 1
        self._park(body)

    def _park(self, body: int) -> None:
        self._p.changeDynamics(body, -1, mass=0.0)
        for link, _ in self._rgba[body]:
            self._p.changeVisualShape(body, link, rgbaColor=INVISIBLE_RGBA)
        self._p.resetBasePositionAndOrientation(body, (0.0, 0.0, PARK_Z_M - body), (0, 0, 0, 1))
        self._p.resetBaseVelocity(body, (0, 0, 0), (0, 0, 0))

