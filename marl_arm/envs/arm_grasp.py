"""ArmGrasp: an arm fetches an object from a tray, one agent per joint (PettingZoo ParallelEnv).

| | |
|---|---|
| Robot | `robot="kuka"` (Kuka iiwa with gripper, default) or `"panda"` (Franka Panda), see `marl_arm.robots` |
| Agents | `joint_0 ... joint_{m-1}` (m = `num_joints`, 2..7), the robot's joints J0, J1, J3, J6, J2, J4, J5 in that order |
| Action space (each agent) | `Discrete(actions_per_joint)`: position-target increments evenly spaced in `[-delta, +delta]` rad; or `Box(-1, 1, (1,), float32)` times `delta` when `continuous=True` |
| Observation space (each agent) | pixels: `Box(0, 255, (image_size, image_size, 3), uint8)` (one more channel with `rgbd`, the depth; three more with `wrist_camera`, the gripper's view), the same camera image for all; state: `Box(-inf, inf, (state_size + m,), float32)`; pixels_proprio: `Dict(pixels=<the image>, proprio=Box(-inf, inf, (12,), float32))`, see `marl_arm.envs.observations` |
| State space | `Box(-inf, inf, (state_size,), float32)`: `state()`, the global state |
| Reward | one team reward: `min(lift / success_height_m, 1)` on the grasp, `-time_penalty` each step, plus potential-based shaping toward the nearest object (horizontal distance, and a quarter of the vertical, measured before the grasp) when `reward_mode="shaped"` |
| Termination | after the automatic grasp (fingertips within 5 cm of the tray floor); truncation at `max_cycles` |
| Info (each agent) | `is_success`, `lift_height` (m), `grasp_attempted`, `cycle` |

Arguments (all keyword, the same on every face; see `ArmGraspConfig` for defaults and ranges):
`robot`, `num_joints`, `actions_per_joint`, `delta`, `continuous`, `obs_type`, `image_size`, `rgbd`, `wrist_camera`, `camera`, `object_set`,
`num_objects`, `max_cycles`, `reward_mode`, `render_mode` and the physics knobs of `ArmGraspConfig`.

While the wrist pitch J5 is not an agent it keeps the gripper pointing down (the robot's
`wrist_down`: `J5 = pi - J1 + J3` on the Kuka, `J5 = J1 - J3` on the Panda); joints that are
neither agents nor J5 hold their home angle. The env joins one robot (`marl_arm.robots`) and the
grasp task (`marl_arm.tasks.grasp`: placement, trigger, reward, success). Increments move the joints' position targets (not
the measured angles), so a seeded episode is a pure function of the seed and the actions.
"""  # noqa: E501 (the table's rows)
from __future__ import annotations

import numpy as np
from gymnasium import spaces
from pettingzoo import ParallelEnv

from marl_arm.envs import actions as action_checks
from marl_arm.envs.config import ArmGraspConfig
from marl_arm.envs.joint_map import (
    agent_names,
    choice_increments,
    controlled_joints,
    wrist_is_coupled,
)
from marl_arm.envs.observations import (
    PROPRIO_FIELDS,
    PROPRIO_SIZE,
    agent_observations,
    field_indices,
    global_state,
    state_size,
)
from marl_arm.robots import ROBOTS
from marl_arm.sim.grasp import attempt_grasp
from marl_arm.sim.scene import TRAY_CENTRE_XY_M, ArmScene, SceneSpec
from marl_arm.tasks.grasp import GraspTask

RENDER_SIZE = 256


class ArmGraspEnv(ParallelEnv):
    """The native ParallelEnv; build it with `arm_grasp_v0.parallel_env(**kwargs)`."""

    metadata = {"name": "arm_grasp_v0", "render_modes": ["rgb_array", "human"],
                "render_fps": 20, "is_parallelizable": True}

    def __init__(self, **kwargs):
        self.config = ArmGraspConfig(**kwargs)
        self.render_mode = self.config.render_mode
        self.possible_agents = agent_names(self.config.num_joints)
        self.agents: list[str] = []
        self.robot = ROBOTS[self.config.robot]()
        self.task = _grasp_task(self.config)
        self._joints = list(controlled_joints(self.robot, self.config.num_joints))
        self._couple_wrist = wrist_is_coupled(self.robot, self.config.num_joints)
        self._increments = choice_increments(self.config.actions_per_joint, self.config.delta)
        self._proprio_indices = field_indices(self.config.num_objects, PROPRIO_FIELDS)
        self._action_spaces = {a: self._make_action_space() for a in self.possible_agents}
        self._observation_spaces = {a: self._make_observation_space()
                                    for a in self.possible_agents}
        self.state_space = spaces.Box(-np.inf, np.inf, (state_size(self.config.num_objects),),
                                      np.float32)
        self.scene = ArmScene(SceneSpec(object_set=self.config.object_set,
                                        num_objects=self.config.num_objects,
                                        image_size=self.config.image_size,
                                        camera=self.config.camera,
                                        gui=self.render_mode == "human"), self.robot)
        self._origin_m = np.array([*TRAY_CENTRE_XY_M, self.scene.floor_z_m])
        self._rng: np.random.Generator | None = None
        self._targets_rad = self.scene.home_rad.copy()
        self._cycle = 0
        self._potential = 0.0

    # -- spaces ---------------------------------------------------------------------------
    def _make_action_space(self) -> spaces.Space:
        if self.config.continuous:
            return spaces.Box(-1.0, 1.0, (1,), np.float32)
        return spaces.Discrete(self.config.actions_per_joint)

    def _make_observation_space(self) -> spaces.Space:
        size = self.config.image_size
        image = spaces.Box(0, 255, (size, size, self.config.image_channels), np.uint8)
        if self.config.obs_type == "pixels":
            return image
        if self.config.obs_type == "pixels_proprio":
            return spaces.Dict({"pixels": image, "proprio": spaces.Box(
                -np.inf, np.inf, (PROPRIO_SIZE,), np.float32)})
        length = state_size(self.config.num_objects) + self.config.num_joints
        return spaces.Box(-np.inf, np.inf, (length,), np.float32)

    def observation_space(self, agent: str) -> spaces.Space:
        return self._observation_spaces[self._known(agent)]

    def action_space(self, agent: str) -> spaces.Space:
        return self._action_spaces[self._known(agent)]

    def _known(self, agent: str) -> str:
        if agent not in self._action_spaces:
            raise ValueError(f"unknown agent {agent!r}; the agents are {self.possible_agents}")
        return agent

    # -- episode --------------------------------------------------------------------------
    def reset(self, seed: int | None = None, options: dict | None = None):
        if seed is not None:
            self._rng = np.random.default_rng(seed)
        elif self._rng is None:
            self._rng = np.random.default_rng()
        self.task.reset(self.scene, self._rng)
        self.agents = list(self.possible_agents)
        self._targets_rad = self.scene.home_rad.copy()
        self._cycle = 0
        self._potential = self.task.potential(self.scene)
        info = {"is_success": False, "lift_height": 0.0, "grasp_attempted": False, "cycle": 0}
        return self._observations(), {a: dict(info) for a in self.agents}

    def step(self, actions: dict):
        if not self.agents:
            raise action_checks.EpisodeOverError(
                "the episode has ended (all agents are done); call reset() before step()")
        action_checks.check_agent_keys(actions, self.agents)
        self._move_targets(self._joint_increments(actions))
        self.scene.arm.command_arm(self._targets_rad)
        self.scene.step(self.config.substeps_per_action)
        self._cycle += 1
        # Shaping is paid for the approach, measured before the grasp: the grasp's own lift moves
        # the gripper away from an object it failed to hold, and must not read as retreating.
        previous, self._potential = self._potential, self.task.potential(self.scene)
        reward = self.task.step_reward(previous, self._potential)
        lift, grasped = 0.0, False
        if self.task.should_trigger(self.scene):
            grasped = True
            lift = float(attempt_grasp(self.scene, self._couple_wrist,
                                       self.task.lift_goal_m).lift_heights_m.max())
            reward += self.task.lift_reward(lift)
        truncated = not grasped and self._cycle >= self.config.max_cycles
        info = {"is_success": self.task.is_success(lift), "lift_height": lift,
                "grasp_attempted": grasped, "cycle": self._cycle}
        observations = self._observations()
        agents = self.agents
        if grasped or truncated:
            self.agents = []
        return (observations, {a: float(reward) for a in agents},
                {a: grasped for a in agents}, {a: truncated for a in agents},
                {a: dict(info) for a in agents})

    def _joint_increments(self, actions: dict) -> np.ndarray:
        """Target increments of the controlled joints, shape (m,), radians, in agent order."""
        if self.config.continuous:
            return np.array([action_checks.continuous_value(a, actions[a]) for a in self.agents]
                            ) * self.config.delta
        n = self.config.actions_per_joint
        return self._increments[[action_checks.discrete_choice(a, actions[a], n)
                                 for a in self.agents]]

    def _move_targets(self, increments_rad: np.ndarray) -> None:
        limits = self.scene.arm.limits
        targets = self._targets_rad.copy()
        targets[self._joints] += increments_rad
        if self._couple_wrist:
            targets = self.robot.wrist_down(targets)
        self._targets_rad = np.clip(targets, limits.lower_rad, limits.upper_rad)

    @property
    def joint_targets_rad(self) -> np.ndarray:
        """The arm's position targets now (shape (7,), radians): what the increments move."""
        return self._targets_rad.copy()

    @property
    def cycle(self) -> int:
        """Steps taken in the current episode."""
        return self._cycle

    @property
    def tray_centre_xy_m(self) -> np.ndarray:
        """Centre of the area where objects are placed, shape (2,), metres."""
        return TRAY_CENTRE_XY_M.copy()

    @property
    def controlled_joints(self) -> list[int]:
        """Arm joint index of each agent, in agent order."""
        return list(self._joints)

    # -- observations ---------------------------------------------------------------------
    def state(self) -> np.ndarray:
        return global_state(self.scene, self._origin_m, self._cycle / self.config.max_cycles)

    def _image(self) -> np.ndarray:
        """The observed image: the fixed camera's (with its depth under `rgbd`), then the wrist
        camera's under `wrist_camera`; (image_size, image_size, image_channels), uint8."""
        image = self.scene.render(depth=self.config.rgbd)
        if self.config.wrist_camera:
            image = np.concatenate([image, self.scene.render_wrist()], axis=2)
        return image

    def _observations(self) -> dict:
        if self.config.obs_type == "pixels":
            image = self._image()
            return {a: image.copy() for a in self.possible_agents}
        if self.config.obs_type == "pixels_proprio":
            image = self._image()
            proprio = self.state()[self._proprio_indices]
            return {a: {"pixels": image.copy(), "proprio": proprio.copy()}
                    for a in self.possible_agents}
        return agent_observations(self.state(), self.possible_agents)

    def render(self):
        if self.render_mode == "rgb_array":
            return self.scene.render(RENDER_SIZE)
        return None

    def close(self) -> None:
        self.scene.close()

    # -- pickling: a pickle carries the configuration, not the episode in flight -----------
    def __getstate__(self) -> dict:
        return {"config": self.config}

    def __setstate__(self, state: dict) -> None:
        self.__init__(**vars(state["config"]))


def _grasp_task(config: ArmGraspConfig) -> GraspTask:
    """The grasp task with the task fields of `config`."""
    return GraspTask(num_objects=config.num_objects, reward_mode=config.reward_mode,
                     success_height_m=config.success_height_m, time_penalty=config.time_penalty,
                     shaping_scale=config.shaping_scale, shaping_gamma=config.shaping_gamma)
