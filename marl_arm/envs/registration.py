"""Registers the arm-grasp ids in PettingZoo's and gymnasium's registries (on `import marl_arm`)."""
from __future__ import annotations

import gymnasium
import pettingzoo

PETTINGZOO_ID = "marl_arm/ArmGrasp-v0"
GYMNASIUM_IDS = {"marl_arm/ArmGraspSingle-v0": "single", "marl_arm/ArmGraspVector-v0": "vector"}
ENV_IDS = (PETTINGZOO_ID, *GYMNASIUM_IDS)


def register_envs() -> None:
    """Add every id of `ENV_IDS` to the registries it belongs to (idempotent)."""
    if PETTINGZOO_ID not in pettingzoo.parallel_registry:
        pettingzoo.register("parallel", PETTINGZOO_ID,
                            entry_point="marl_arm.envs.arm_grasp_v0:parallel_env")
        pettingzoo.register("aec", PETTINGZOO_ID, entry_point="marl_arm.envs.arm_grasp_v0:env")
    for env_id, face in GYMNASIUM_IDS.items():
        if env_id not in gymnasium.registry:
            gymnasium.register(env_id,
                               entry_point="marl_arm.envs.single_agent:ArmGraspSingleAgentEnv",
                               kwargs={"face": face}, disable_env_checker=True)
