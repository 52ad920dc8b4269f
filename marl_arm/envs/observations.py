"""The documented layout of the state vectors.

`state()` (the global state, for centralised critics and mixers) is, in this order, float32:

| field                | size            | unit                                             |
|----------------------|-----------------|--------------------------------------------------|
| `joint_angles`       | 7               | rad, measured, J0..J6                            |
| `grasp_point`        | 3               | m, relative to the tray centre at floor height   |
| `fingertip_height`   | 1               | m above the tray floor                           |
| `object_offsets`     | 3 * num_objects | m, object position minus grasp point             |
| `progress`           | 1               | step / max_cycles                                |

An agent's `obs_type="state"` observation is that vector followed by the agent's one-hot id
(size num_joints).

With `obs_type="pixels_proprio"` each observation is a dict: `"pixels"`, the camera image, and
`"proprio"`, what the arm knows about itself (`PROPRIO_FIELDS`: `state()` without the object
offsets, float32, size `PROPRIO_SIZE`), as the vision-grasping policies of QT-Opt see joint
readings beside the image and never the object's pose.
"""
from __future__ import annotations

import numpy as np


def state_fields(num_objects: int) -> list[tuple[str, int]]:
    """(name, size) of each field of `state()`, in order."""
    return [("joint_angles", 7), ("grasp_point", 3), ("fingertip_height", 1),
            ("object_offsets", 3 * num_objects), ("progress", 1)]


def state_size(num_objects: int) -> int:
    """Length of the `state()` vector."""
    return sum(size for _, size in state_fields(num_objects))


def global_state(scene, origin_m: np.ndarray, progress: float) -> np.ndarray:
    """The `state()` vector of `scene` (an `ArmScene`), shape (state_size,), float32."""
    grasp_point = scene.arm.grasp_point()
    offsets = scene.object_positions() - grasp_point
    height = scene.arm.fingertip_bottom_z() - scene.floor_z_m
    return np.concatenate([scene.arm.joint_angles(), grasp_point - origin_m, [height],
                           offsets.ravel(), [progress]]).astype(np.float32)


PROPRIO_FIELDS = ("joint_angles", "grasp_point", "fingertip_height", "progress")
PROPRIO_SIZE = 12


def field_indices(num_objects: int, names: tuple[str, ...]) -> list[int]:
    """Where the fields `names` lie in `state()`, in `state()`'s order (e.g. `PROPRIO_FIELDS`:
    `PROPRIO_SIZE` indices). Raises ValueError for a name `state()` has no field of."""
    fields = state_fields(num_objects)
    unknown = sorted(set(names) - {name for name, _ in fields})
    if unknown:
        raise ValueError(f"state() has no field {unknown}; its fields: {[n for n, _ in fields]}")
    indices, start = [], 0
    for name, size in fields:
        if name in names:
            indices += range(start, start + size)
        start += size
    return indices


def agent_observations(state: np.ndarray, agents: list[str]) -> dict[str, np.ndarray]:
    """Each agent's state observation: `state` then its one-hot id, shape (state_size + m,)."""
    eye = np.eye(len(agents), dtype=np.float32)
    return {agent: np.concatenate([state, eye[k]]) for k, agent in enumerate(agents)}
