"""Reference controllers for every table: random, a preset program and a scripted IK controller.

Each is a policy object with `act(env, observations) -> {agent: action}` over an `ArmGraspEnv`;
the preset and scripted ones read privileged state from the env (the scripted one the object's
position), but all of them act only through the env's own per-joint actions.
"""
from baselines.policies import POLICIES, PresetProgramPolicy, RandomPolicy, ScriptedIKPolicy
from marl_arm.evaluation import EpisodeStats, evaluate_policy

__all__ = ["POLICIES", "EpisodeStats", "PresetProgramPolicy", "RandomPolicy",
           "ScriptedIKPolicy", "evaluate_policy"]
