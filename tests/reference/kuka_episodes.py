"""Digests of seeded Kuka episodes: `python tests/reference/kuka_episodes.py` records them.

`kuka_episodes.json` holds, per kind of CPU (`marl_arm.provenance.numerics_kind()`: numpy,
OpenBLAS and torch pick their kernels by CPU, and the last bits differ between kinds) and for
each case below, one SHA-256 per seeded episode over everything
the env returned (every agent's observations, rewards, terminations, truncations, infos, and
`state()` after reset and after every step), plus the episode's length and outcome for readable
failures. `tests/test_kuka_reference.py` replays the cases and requires the same digests, so a
restructuring that changes any Kuka episode, bit for bit, fails. Re-record only when a change of
the Kuka's behaviour is intended, and say so in the commit.

Cases cover both observation types, the cube and the training objects, random actions and the
scripted controller (episodes that end in a grasp), continuous actions, shaped rewards, several
objects, and the joint counts where J6/J2 become agents (m=5) and where J5 is an agent (m=7).
"""
from __future__ import annotations

import hashlib
import json
import os
import sys

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
FIXTURE = os.path.join(HERE, "kuka_episodes.json")

# name -> (env keywords, policy "random" or "scripted", seeds)
CASES = {
    "state-cube-random": (dict(obs_type="state", object_set="cube", max_cycles=40),
                          "random", (0, 1, 2)),
    "pixels-cube-random": (dict(obs_type="pixels", object_set="cube", image_size=32,
                                max_cycles=30), "random", (3, 4)),
    "state-train-random": (dict(obs_type="state", object_set="train", max_cycles=40),
                           "random", (5, 6)),
    "state-cube-scripted": (dict(obs_type="state", object_set="cube"), "scripted",
                            (1000, 1001, 1002, 1003)),
    "state-train-scripted": (dict(obs_type="state", object_set="train"), "scripted",
                             (1000, 1001, 1002)),
    "pixels-train-scripted": (dict(obs_type="pixels", object_set="train", image_size=32),
                              "scripted", (1004, 1005)),
    "state-cube-scripted-m5": (dict(obs_type="state", object_set="cube", num_joints=5),
                               "scripted", (2000, 2001)),
    "state-cube-random-m7": (dict(obs_type="state", object_set="cube", num_joints=7,
                                  max_cycles=30), "random", (7,)),
    "state-cube-scripted-continuous": (dict(obs_type="state", object_set="cube",
                                            continuous=True), "scripted", (2002, 2003)),
    "state-train-shaped-random": (dict(obs_type="state", object_set="train", num_objects=2,
                                       reward_mode="shaped", shaping_scale=5.0, max_cycles=30),
                                  "random", (8,)),
}


def _update(digest, env, observations, rewards=None, terminations=None, truncations=None,
            infos=None) -> None:
    for agent in env.possible_agents:
        if agent in observations:
            digest.update(np.ascontiguousarray(observations[agent]).tobytes())
    for table in (rewards, terminations, truncations):
        if table is not None:
            digest.update(np.array([table[a] for a in sorted(table)], np.float64).tobytes())
    if infos is not None:
        digest.update(json.dumps(infos, sort_keys=True, default=repr).encode())
    digest.update(env.state().tobytes())


def _random_actions(env, rng: np.random.Generator) -> dict:
    if env.config.continuous:
        return {a: rng.uniform(-1, 1, (1,)).astype(np.float32) for a in env.agents}
    return {a: int(rng.integers(env.config.actions_per_joint)) for a in env.agents}


def episode_record(env, policy_name: str, seed: int) -> dict:
    """Digest, length and outcome of one seeded episode of `env` under the named policy."""
    from baselines import ScriptedIKPolicy

    policy = ScriptedIKPolicy() if policy_name == "scripted" else None
    rng = np.random.default_rng(seed + 10_000)
    observations, infos = env.reset(seed=seed)
    digest = hashlib.sha256()
    _update(digest, env, observations, infos=infos)
    steps, info = 0, {}
    while env.agents:
        actions = policy.act(env, observations) if policy else _random_actions(env, rng)
        observations, rewards, terminations, truncations, infos = env.step(actions)
        _update(digest, env, observations, rewards, terminations, truncations, infos)
        steps, info = steps + 1, infos[env.possible_agents[0]]
    return {"seed": seed, "digest": digest.hexdigest(), "steps": steps,
            "is_success": bool(info["is_success"]), "grasp_attempted": info["grasp_attempted"]}


def case_records(name: str) -> list[dict]:
    """The episode records of case `name`, all from one env instance in seed order."""
    from marl_arm.envs.arm_grasp import ArmGraspEnv

    kwargs, policy_name, seeds = CASES[name]
    env = ArmGraspEnv(**kwargs)
    try:
        return [episode_record(env, policy_name, seed) for seed in seeds]
    finally:
        env.close()


def main() -> None:
    """Record every case on this kind of CPU, keeping the other kinds' records."""
    from marl_arm.provenance import numerics_kind

    with open(FIXTURE) as stream:
        by_kind = json.load(stream)
    records = by_kind[numerics_kind()] = {}
    for name in CASES:
        records[name] = case_records(name)
        print(name, [(r["steps"], r["is_success"]) for r in records[name]], flush=True)
    with open(FIXTURE, "w") as stream:
        json.dump(by_kind, stream, indent=1, sort_keys=True)
        stream.write("\n")


if __name__ == "__main__":
    sys.path.insert(0, os.path.dirname(os.path.dirname(HERE)))
    main()
