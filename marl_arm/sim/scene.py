"""The scene: one pybullet client holding an arm, the tray, the objects and the camera.

The arm is a robot description passed in (`marl_arm.robots`); where the objects go is the task's
choice (`marl_arm.tasks`): the scene loads and places what it is told. Built once per instance;
an episode reset only moves bodies (no `resetSimulation`; a URDF is
loaded only when its object is not in the cache, and the client is rebuilt after
`REBUILD_AFTER_LOADS` loads to bound pybullet's memory). Units: metres, radians, seconds.
Picklable: a pickle carries the constructor arguments, and unpickling builds a fresh scene (the
episode in flight is not carried).
"""
from __future__ import annotations

import contextlib
import os
from dataclasses import dataclass

import numpy as np
import pybullet
import pybullet_data

from marl_arm.sim.arm import ArmBody
from marl_arm.sim.assets import CUBE_RGBA, TRAY_URDF, object_urdfs
from marl_arm.sim.camera import Camera, WristCamera
from marl_arm.sim.client import Client
from marl_arm.sim.kinematics import ArmKinematics
from marl_arm.sim.objects import ObjectCache

TIMESTEP_S = 1.0 / 240.0
TRAY_POSITION_M = (0.64, 0.075, -0.19)
TRAY_CENTRE_XY_M = np.array([0.62, 0.075])
SETTLE_SUBSTEPS = 24
OBJECT_CACHE_SIZE = 16
# pybullet keeps ~70 kB of every removed body; a fresh client after this many object loads
# bounds that (about 10 ms to rebuild; the episode does not depend on it).
REBUILD_AFTER_LOADS = 128
DROP_CLEARANCE_M = 0.002
# Free motion needs few solver iterations (at 10 instead of 20 the physics of a step costs about
# 15% less, and the scripted controller succeeds as often); the grasp (`precise_contacts`) uses
# pybullet's 50.
MOTION_SOLVER_ITERATIONS = 10
CONTACT_SOLVER_ITERATIONS = 50
# The home pose puts the grasp point this high above the tray centre, gripper down; it is solved
# with the reduced-chain IK from the robot's guess at construction.
HOME_HEIGHT_M = 0.20


@dataclass(frozen=True)
class SceneSpec:
    """What a scene is built from (also what its pickle carries).

    Attributes:
        object_set: `"train"`, `"test"` or `"cube"` (see `marl_arm.sim.assets`).
        num_objects: objects placed in the tray each episode.
        image_size: camera image width and height, pixels.
        camera: the camera's view, a key of `marl_arm.sim.camera.CAMERA_VIEWS`.
        gui: open pybullet's GUI window instead of the headless DIRECT client.
    """

    object_set: str = "train"
    num_objects: int = 1
    image_size: int = 64
    camera: str = "wide"
    gui: bool = False


class ArmScene:
    """The physics and the camera of one environment instance.

    Args:
        spec: what the scene holds besides the arm.
        robot: the arm, a `marl_arm.robots.Robot`.
    """

    def __init__(self, spec: SceneSpec, robot):
        self.spec = spec
        self.robot = robot
        if spec.gui and not os.environ.get("DISPLAY"):
            raise RuntimeError("render_mode='human' opens a pybullet window and needs a display "
                               "(DISPLAY is not set); use render_mode='rgb_array' instead")
        self._urdfs = object_urdfs(spec.object_set)
        self.kinematics = ArmKinematics(robot)
        self._p = None
        self._build_world()
        home_target = np.array([*TRAY_CENTRE_XY_M, self.floor_z_m + HOME_HEIGHT_M])
        self.home_rad = self.kinematics.solve(home_target, robot.home_guess_rad(),
                                              robot.position_joints)
        self.objects: list[int] = []
        self.object_rest_z_m = np.zeros(spec.num_objects)

    def _build_world(self) -> None:
        """Connect a fresh pybullet client and load the tray and the arm into it."""
        if self._p is not None:
            self._p.disconnect()
        self._p = Client(connection_mode=pybullet.GUI if self.spec.gui else pybullet.DIRECT)
        self._p.setAdditionalSearchPath(pybullet_data.getDataPath())
        self._p.setPhysicsEngineParameter(deterministicOverlappingPairs=1,
                                          numSolverIterations=MOTION_SOLVER_ITERATIONS)
        self._p.setGravity(0, 0, -9.81)
        self._p.setTimeStep(TIMESTEP_S)
        self.tray = self._p.loadURDF(TRAY_URDF, TRAY_POSITION_M, (0, 0, 1, 0), useFixedBase=True)
        self.arm = ArmBody(self._p, self.robot)
        self.camera = Camera(self._p, self.spec.image_size, self.spec.camera)
        self.wrist_camera = WristCamera(self._p, self.spec.image_size)
        self._cache = ObjectCache(self._p, max(OBJECT_CACHE_SIZE, self.spec.num_objects),
                                  CUBE_RGBA if self.spec.object_set == "cube" else None)
        self.floor_z_m = self._measure_floor_z()
        self._snapshot: int | None = None
        self._snapshot_bodies: tuple[int, ...] = ()

    def _measure_floor_z(self) -> float:
        start = (*TRAY_CENTRE_XY_M, 1.0)
        end = (*TRAY_CENTRE_XY_M, -1.0)
        hit = self._p.rayTest(start, end)[0]
        if hit[0] != self.tray:
            raise RuntimeError("the ray down the tray's centre did not hit the tray")
        return float(hit[3][2])

    @property
    def num_object_urdfs(self) -> int:
        """How many URDFs the object set holds (what `reset`'s indices index)."""
        return len(self._urdfs)

    def reset(self, urdf_indices) -> None:
        """Start an episode: arm at `home_rad`, the objects `urdf_indices` (one per object, into
        the sorted object set) loaded but not yet placed: `place_objects` next."""
        if self._cache.loads >= REBUILD_AFTER_LOADS:
            self._build_world()
        self.objects = self._cache.load([self._urdfs[i] for i in urdf_indices])
        self._restore_snapshot()
        self._cache.activate(self.objects)
        self.arm.reset(self.home_rad)

    def place_objects(self, xy_m: np.ndarray, yaw_rad: np.ndarray) -> None:
        """Drop each object upright on the tray floor at `xy_m` (shape (num_objects, 2), metres)
        turned by `yaw_rad` (shape (num_objects,)), and let them settle."""
        for body, (x, y), angle in zip(self.objects, xy_m, yaw_rad):
            self._drop_on_floor(body, x, y, angle)
        self.step(SETTLE_SUBSTEPS)
        self.object_rest_z_m = self.object_positions()[:, 2].copy()

    def _restore_snapshot(self) -> None:
        """Return the whole world, solver warm-start included, to one saved state.

        Teleporting bodies alone leaves the solver's cached impulses from the last episode, and
        the episode would then depend on its predecessors. The snapshot holds every cached body
        parked and the arm at home; it is taken again whenever the set of loaded bodies changes.
        """
        bodies = self._cache.bodies()
        if self._snapshot is not None and bodies == self._snapshot_bodies:
            self._p.restoreState(self._snapshot)
            return
        if self._snapshot is not None:
            self._p.removeState(self._snapshot)
        self._cache.park_all()
        self.arm.reset(self.home_rad)
        self._snapshot = self._p.saveState()
        self._snapshot_bodies = bodies

    def _drop_on_floor(self, body: int, x: float, y: float, yaw: float) -> None:
        orientation = self._p.getQuaternionFromEuler((0.0, 0.0, float(yaw)))
        self._p.resetBasePositionAndOrientation(body, (x, y, 0.0), orientation)
        bottom = self._p.getAABB(body)[0][2]
        self._p.resetBasePositionAndOrientation(
            body, (x, y, self.floor_z_m - bottom + DROP_CLEARANCE_M), orientation)
        self._p.resetBaseVelocity(body, (0, 0, 0), (0, 0, 0))

    @contextlib.contextmanager
    def precise_contacts(self):
        """Solve contacts with `CONTACT_SOLVER_ITERATIONS` inside the block (the grasp).

        At 20 iterations a well-placed cube was lifted in 92% of grasps instead of 100%; the
        free motion between grasps runs at `MOTION_SOLVER_ITERATIONS`.
        """
        self._p.setPhysicsEngineParameter(numSolverIterations=CONTACT_SOLVER_ITERATIONS)
        try:
            yield
        finally:
            self._p.setPhysicsEngineParameter(numSolverIterations=MOTION_SOLVER_ITERATIONS)

    def step(self, substeps: int) -> None:
        """Advance the physics by `substeps` steps of `TIMESTEP_S`."""
        for _ in range(substeps):
            self._p.stepSimulation()

    def object_positions(self) -> np.ndarray:
        """Positions of the episode's objects, shape (num_objects, 3), metres."""
        return np.array([self._p.getBasePositionAndOrientation(b)[0] for b in self.objects])

    def object_poses(self) -> np.ndarray:
        """Positions and quaternions (x, y, z, w) of the objects, shape (num_objects, 7)."""
        return np.array([np.concatenate(self._p.getBasePositionAndOrientation(b))
                         for b in self.objects])

    def object_speeds_m_s(self) -> np.ndarray:
        """Linear speed of each object, shape (num_objects,), metres per second."""
        return np.array([np.linalg.norm(self._p.getBaseVelocity(b)[0]) for b in self.objects])

    def arm_contacts(self) -> np.ndarray:
        """Whether each object touches the arm now, shape (num_objects,), bool."""
        return np.array([bool(self._p.getContactPoints(self.arm.body, b)) for b in self.objects])

    def near_arm(self, distance_m: float) -> np.ndarray:
        """Whether any part of the arm is within `distance_m` of each object, shape
        (num_objects,), bool."""
        return np.array([bool(self._p.getClosestPoints(self.arm.body, b, distance_m))
                         for b in self.objects])

    def object_names(self) -> list[str]:
        """The URDF robot name of each of the episode's objects (e.g. "blob812")."""
        return [self._p.getBodyInfo(b)[1].decode() for b in self.objects]

    def object_sizes_m(self) -> np.ndarray:
        """Each object's axis-aligned bounding box (its extent in x, y and z), shape
        (num_objects, 3), metres."""
        return np.array([np.subtract(*self._p.getAABB(b)[::-1]) for b in self.objects])

    def lift_heights_m(self) -> np.ndarray:
        """How far each object is above where it rested at reset, shape (num_objects,), metres."""
        return self.object_positions()[:, 2] - self.object_rest_z_m

    def render(self, size: int | None = None, depth: bool = False) -> np.ndarray:
        """The camera image, shape (size, size, 3), uint8, or (size, size, 4) with `depth` (the
        camera's depth channel last); `size` defaults to `image_size`."""
        return self.camera.render(size, depth)

    def render_wrist(self) -> np.ndarray:
        """The wrist camera's image at the grasp point, shape (image_size, image_size, 3)."""
        return self.wrist_camera.render(self.arm.grasp_point())

    def close(self) -> None:
        """Disconnect both pybullet clients (the scene's and the kinematics copy's)."""
        if self._p is not None:
            self._p.disconnect()
            self.kinematics.close()
            self._p = None

    def __getstate__(self) -> dict:
        return {"spec": self.spec, "robot": self.robot}

    def __setstate__(self, state: dict) -> None:
        self.__init__(state["spec"], state["robot"])
