"""Version 0 of the arm-grasp task, in PettingZoo's module layout.

    from marl_arm.envs import arm_grasp_v0
    env = arm_grasp_v0.parallel_env(num_joints=3, obs_type="state")   # ParallelEnv (native)
    aec = arm_grasp_v0.env(num_joints=3)                              # AEC, order-enforced

See `marl_arm.envs.arm_grasp` for the table of agents, spaces and arguments. The gymnasium faces
`marl_arm/ArmGraspSingle-v0` and `marl_arm/ArmGraspVector-v0` share this version number: they
wrap this env and change with it.

### Version History

A change that gives other episodes for the same seed and keywords, or other spaces, gets a new
version (`arm_grasp_v1`, `-v1` ids) and a line here; a new keyword whose default keeps the
episodes does not.

* v0: the first version (marl-arm 0.1.0). One agent per controlled arm joint (`num_joints`
  2..7, in a fixed joint order), each choosing one of `actions_per_joint` position-target
  increments in `[-delta, +delta]` rad (or a `Box(-1, 1, (1,))` when `continuous`); pixel
  (camera above the tray) or state observations and a global `state()`; `num_objects` objects
  from the `cube`, `train` or `test` set placed uniformly at random in the tray; an automatic
  grasp and vertical lift when the fingertips come near the tray floor, which ends the episode,
  and truncation at `max_cycles`; one team reward graded by the lift height, with a time cost
  and optional potential-based shaping (`reward_mode`).
"""
from __future__ import annotations

from pettingzoo.utils.conversions import parallel_to_aec, parallel_to_aec_wrapper

from marl_arm.envs.arm_grasp import ArmGraspEnv


def parallel_env(**kwargs) -> ArmGraspEnv:
    """The native ParallelEnv, one agent per joint; keywords as in `ArmGraspConfig`."""
    return ArmGraspEnv(**kwargs)


def raw_env(**kwargs):
    """The AEC view of the ParallelEnv, without PettingZoo's order-enforcing wrapper."""
    return parallel_to_aec_wrapper(ArmGraspEnv(**kwargs))


def env(**kwargs):
    """The AEC view of the ParallelEnv, order-enforced (PettingZoo's `env()` convention)."""
    return parallel_to_aec(ArmGraspEnv(**kwargs))
