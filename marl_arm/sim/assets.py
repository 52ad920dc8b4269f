"""Where the scene's files live, and the object sets.

The `train`/`test` split of `pybullet_data/random_urdfs` follows pybullet's KukaDiverseObjectEnv:
the 100 folders whose name ends in 0 are the held-out test set, the other 900 the training set.
"""
from __future__ import annotations

import functools
import glob
import os

import pybullet_data

DATA_DIR = pybullet_data.getDataPath()
TRAY_URDF = "tray/traybox.urdf"
CUBE_URDF = "cube_small.urdf"
OBJECT_SETS = ("train", "test", "cube")
# The cube's URDF is white, which the camera barely tells from the steel tray floor.
CUBE_RGBA = (0.85, 0.15, 0.1, 1.0)


@functools.lru_cache(maxsize=None)
def object_urdfs(object_set: str) -> tuple[str, ...]:
    """Sorted absolute URDF paths of one object set (`"train"`, `"test"` or `"cube"`)."""
    if object_set == "cube":
        return (os.path.join(DATA_DIR, CUBE_URDF),)
    if object_set == "test":
        pattern = "random_urdfs/*0/*.urdf"
    elif object_set == "train":
        pattern = "random_urdfs/*[1-9]/*.urdf"
    else:
        raise ValueError(f"object_set must be one of {OBJECT_SETS}, got {object_set!r}")
    paths = tuple(sorted(glob.glob(os.path.join(DATA_DIR, pattern))))
    if not paths:
        raise FileNotFoundError(f"no URDFs match {pattern!r} under {DATA_DIR}")
    return paths
