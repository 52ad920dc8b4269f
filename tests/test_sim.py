"""The simulation layer on its own, for every robot: joint table, floor, object sets, cache, grasp,
pickling."""
from __future__ import annotations

import multiprocessing
import pickle

import numpy as np
import pytest

from benchmarks_path import grasp_success_rate
from marl_arm.robots import ROBOTS
from marl_arm.sim.assets import object_urdfs
from marl_arm.sim.scene import ArmScene, SceneSpec
from marl_arm.tasks.grasp import GraspTask

robots = pytest.mark.parametrize("robot", sorted(ROBOTS))


def _scene(robot: str = "kuka", **spec) -> ArmScene:
    return ArmScene(SceneSpec(**spec), ROBOTS[robot]())


def _reset(scene: ArmScene, rng: np.random.Generator) -> None:
    GraspTask(num_objects=scene.spec.num_objects).reset(scene, rng)


def test_object_sets_split_like_kuka_diverse():
    train, test = object_urdfs("train"), object_urdfs("test")
    assert len(train) == 900 and len(test) == 100
    assert not set(train) & set(test)
    assert all(path.split("/")[-2].endswith("0") for path in test)
    assert len(object_urdfs("cube")) == 1
    with pytest.raises(ValueError, match="object_set"):
        object_urdfs("kitchen")


@robots
def test_joint_table_comes_from_the_model(robot):
    scene = _scene(robot, object_set="cube")
    assert scene.arm.arm_joints == tuple(range(7))
    lower, upper = scene.arm.limits.lower_rad, scene.arm.limits.upper_rad
    assert np.all(lower < 0) and np.all(upper >= 0) and np.all(upper - lower > 2.0)
    assert np.all((lower <= scene.home_rad) & (scene.home_rad <= upper))
    assert scene.floor_z_m == pytest.approx(-0.175, abs=0.01)


@robots
def test_wrist_rule_points_the_gripper_down(robot):
    scene = _scene(robot, object_set="cube")
    home = scene.home_rad
    for d1, d3 in [(-0.3, -0.2), (0.0, 0.0), (0.3, 0.4)]:
        q = home.copy()
        q[1] += d1
        q[3] += d3
        scene.arm.reset(scene.robot.wrist_down(q))
        tips = scene.arm.fingertip_positions()
        assert abs(tips[0, 2] - tips[1, 2]) < 2e-3
        flange = scene._p.getLinkState(scene.arm.body, scene.arm.arm_joints[-1])[5]
        axis = np.array(scene._p.getMatrixFromQuaternion(flange)).reshape(3, 3)[:, 2]
        np.testing.assert_allclose(axis, [0.0, 0.0, -1.0], atol=1e-3)  # the flange points down


@robots
def test_home_pose_is_above_the_tray_centre(robot):
    scene = _scene(robot, object_set="cube")
    _reset(scene, np.random.default_rng(0))
    point = scene.arm.grasp_point()
    assert point[2] - scene.floor_z_m == pytest.approx(0.20, abs=0.02)
    np.testing.assert_allclose(point[:2], [0.62, 0.075], atol=0.01)


def test_objects_rest_on_the_floor_inside_the_tray():
    scene = _scene(object_set="train", num_objects=3)
    rng = np.random.default_rng(4)
    for _ in range(5):
        _reset(scene, rng)
        positions = scene.object_positions()
        assert positions.shape == (3, 3)
        assert np.all(np.abs(positions[:, 0] - 0.62) < 0.16)
        assert np.all(np.abs(positions[:, 1] - 0.075) < 0.18)
        assert np.all(positions[:, 2] < scene.floor_z_m + 0.12)
        sizes = scene.object_sizes_m()  # the random URDFs are a few to 20 cm across
        assert sizes.shape == (3, 3) and np.all(sizes > 0.005) and np.all(sizes < 0.3)
        assert all(name.startswith("blob") for name in scene.object_names())


def test_an_object_drawn_twice_is_two_bodies_in_the_tray():
    """Three cubes are three bodies at three places (the cache once held one body a URDF, and
    the cube set has one: a single cube placed three times); an episode of one cube after them
    uses the first body, as an episode of one cube always has."""
    scene = _scene(object_set="cube", num_objects=3)
    rng = np.random.default_rng(0)
    _reset(scene, rng)
    assert len(set(scene.objects)) == 3
    positions = scene.object_positions()
    gaps = [np.linalg.norm(positions[i, :2] - positions[j, :2])
            for i in range(3) for j in range(i + 1, 3)]
    assert min(gaps) > 0.03 and np.all(positions[:, 2] < scene.floor_z_m + 0.12)
    first = scene.objects[0]
    scene.reset([0])
    assert scene.objects == [first]


def test_a_client_binds_each_function_once():
    """A pybullet function looked up through the client is bound once (kept on the client);
    `disconnect` is looked up anew, and marks the client disconnected."""
    import pybullet

    from marl_arm.sim.client import Client

    client = Client(connection_mode=pybullet.DIRECT)
    assert client.getNumBodies() == 0 and client.getNumBodies is client.getNumBodies
    client.disconnect()
    assert "disconnect" not in vars(client) and client._client == -1


def test_memory_is_bounded_by_rebuilding_after_many_loads(monkeypatch):
    import marl_arm.sim.scene as scene_module

    monkeypatch.setattr(scene_module, "REBUILD_AFTER_LOADS", 5)
    scene = _scene(object_set="train")
    rng = np.random.default_rng(0)
    arms = set()
    for _ in range(12):
        _reset(scene, rng)
        arms.add(id(scene.arm))
        assert scene._cache.loads <= 5
    assert len(arms) >= 2
    assert scene.render().shape == (64, 64, 3)


def test_parked_objects_are_invisible_and_static():
    scene = _scene(object_set="train")
    rng = np.random.default_rng(0)
    for _ in range(6):
        _reset(scene, rng)
    parked = [b for b in scene._cache.bodies() if b not in scene.objects]
    assert len(parked) >= 3
    for body in parked:
        assert scene._p.getDynamicsInfo(body, -1)[0] == 0.0
        assert all(shape[7][3] == 0.0 for shape in scene._p.getVisualShapeData(body))
    assert all(shape[7][3] > 0.0 for shape in scene._p.getVisualShapeData(scene.objects[0]))


def test_an_object_is_loaded_once():
    rng = np.random.default_rng(0)
    cube = _scene(object_set="cube")
    _reset(cube, rng)
    first = cube.objects
    _reset(cube, rng)
    assert cube.objects == first


@pytest.mark.parametrize("robot,object_set,offset_m,required", [
    ("kuka", "cube", 0.02, 0.95), ("kuka", "train", 0.0, 0.9),
    ("panda", "cube", 0.02, 0.95), ("panda", "train", 0.0, 0.75),  # measured 0.80 (panda.py)
])
def test_grasp_lifts_an_object_it_is_placed_over(robot, object_set, offset_m, required):
    result = grasp_success_rate(object_set, trials=40, offset_m=offset_m, success_m=0.1, seed=0,
                                robot=robot)
    assert result["success_rate"] >= required, result


@robots
def test_scene_pickles_as_its_spec_and_robot(robot):
    spec = SceneSpec(object_set="cube", image_size=24)
    clone = pickle.loads(pickle.dumps(ArmScene(spec, ROBOTS[robot]())))
    assert clone.spec == spec and clone.robot == ROBOTS[robot]()
    _reset(clone, np.random.default_rng(0))
    assert clone.render().shape == (24, 24, 3)


def _build_and_step(config_kwargs: dict) -> float:
    from marl_arm.envs.arm_grasp import ArmGraspEnv

    env = ArmGraspEnv(**config_kwargs)
    env.reset(seed=0)
    _, rewards, *_ = env.step({a: 1 for a in env.agents})
    return rewards["joint_0"]


def test_env_starts_in_a_spawned_worker():
    context = multiprocessing.get_context("spawn")
    with context.Pool(1) as pool:
        reward = pool.apply(_build_and_step, ({"obs_type": "state", "object_set": "cube"},))
    assert reward == pytest.approx(-0.01)


def _projected_pixels(camera, corners_m) -> tuple[np.ndarray, float]:
    """Pixel coordinates of world points through `camera`'s matrices, and the area (pixels^2)
    of their bounding box."""
    view = np.array(camera._view).reshape(4, 4).T  # pybullet's matrices are column-major
    projection = np.array(camera._projection).reshape(4, 4).T
    points = np.c_[corners_m, np.ones(len(corners_m))] @ (projection @ view).T
    ndc = points[:, :2] / points[:, 3:]
    pixels = (ndc + 1) / 2 * camera.image_size
    extent = pixels.max(0) - pixels.min(0)
    return pixels, float(extent[0] * extent[1])


def test_the_tray_view_shows_the_object_larger_and_whole():
    """`camera="tray"` narrows the view onto where objects lie: the cube's projected box is at
    least 1.8x the wide view's in area, and it stays inside the image wherever it is placed."""
    from itertools import product

    from marl_arm.envs.arm_grasp import ArmGraspEnv

    envs = {view: ArmGraspEnv(camera=view, object_set="cube") for view in ("wide", "tray")}
    for seed in range(10):
        areas = {}
        for view, env in envs.items():
            env.reset(seed=seed)
            scene = env.scene
            low, high = scene._p.getAABB(scene.objects[0])
            corners = np.array(list(product(*zip(low, high))))
            pixels, areas[view] = _projected_pixels(scene.camera, corners)
            assert (pixels >= 0).all() and (pixels <= scene.camera.image_size).all(), view
        assert areas["tray"] >= 1.8 * areas["wide"], (seed, areas)
