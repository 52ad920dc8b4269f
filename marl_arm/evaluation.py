"""Seeded evaluation of any policy over whole episodes of the ParallelEnv.

A policy is an object with `act(env, observations) -> {agent: action}`: the reference controllers
of `baselines/` read privileged state from `env`, learned policies read `observations` (what the
last `reset`/`step` returned). The single-agent faces are the same simulation, so every policy is
evaluated on the `ArmGraspEnv` it would drive.
"""
from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
from scipy import stats

from marl_arm.envs.arm_grasp import ArmGraspEnv


@dataclass(frozen=True)
class EpisodeStats:
    """Outcome of a batch of episodes.

    Attributes:
        successes: per episode, whether an object was lifted, shape (episodes,).
        steps: per episode, steps taken, shape (episodes,).
        seconds: wall clock of the whole batch, seconds.
        seeds: the episodes' seeds, shape (episodes,).
    """

    successes: np.ndarray
    steps: np.ndarray
    seconds: float
    seeds: np.ndarray

    @property
    def seconds_per_task(self) -> float:
        """Average wall clock of one episode, seconds."""
        return self.seconds / len(self.successes)

    @property
    def success_rate(self) -> float:
        return float(self.successes.mean())

    @property
    def mean_success_steps(self) -> float:
        """Average steps of the successful episodes (NaN when there is none)."""
        won = self.steps[self.successes]
        return float(won.mean()) if won.size else float("nan")

    def wilson_interval(self) -> tuple[float, float]:
        """The 95% Wilson score interval of the success rate."""
        return wilson_interval(int(self.successes.sum()), len(self.successes))

    def summary(self) -> dict:
        """The JSON record of these episodes: rate with its Wilson CI, steps per success, time
        per task, first seed and the per-episode outcomes."""
        low, high = self.wilson_interval()
        return {"success_rate": self.success_rate, "success_ci95_low": low,
                "success_ci95_high": high, "mean_success_steps": self.mean_success_steps,
                "seconds_per_task": self.seconds_per_task, "episodes": len(self.successes),
                "first_seed": int(self.seeds[0]),
                "episode_successes": [int(s) for s in self.successes],
                "episode_steps": [int(s) for s in self.steps]}


def wilson_interval(successes: int, trials: int, z: float = 1.96) -> tuple[float, float]:
    """Wilson score interval of a rate of `successes` out of `trials` (scipy's `binomtest`).

    `z` is the normal quantile of the interval (1.96: 95%). No trials give (NaN, NaN): a rate
    of nothing has no interval, and a table prints it as missing.
    """
    if trials < 1:
        return float("nan"), float("nan")
    confidence = float(2 * stats.norm.cdf(z) - 1)
    interval = stats.binomtest(int(successes), int(trials)).proportion_ci(
        confidence_level=confidence, method="wilson")
    return float(interval.low), float(interval.high)


def evaluate_policy(policy, env: ArmGraspEnv, seeds) -> EpisodeStats:
    """Run one episode per seed with `policy.act(env, observations)`; returns `EpisodeStats`."""
    successes, steps, seeds = [], [], [int(s) for s in seeds]
    start = time.perf_counter()
    for seed in seeds:
        observations, _ = env.reset(seed=seed)
        info, count = {}, 0
        while env.agents:
            observations, _, _, _, infos = env.step(policy.act(env, observations))
            info, count = infos[env.possible_agents[0]], count + 1
        successes.append(bool(info["is_success"]))
        steps.append(count)
    return EpisodeStats(np.array(successes), np.array(steps), time.perf_counter() - start,
                        np.array(seeds))
