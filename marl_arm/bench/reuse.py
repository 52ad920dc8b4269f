"""A run is trained once per config, whatever study asks for it.

Several studies declare the same training run: the headline's pixel row on the cube is the pixel
recipe's last row and the `pixels` study's dqn row (same config, seeds, budget and evaluation
seeds), the joints study's m=3 rows are the action-space study's dqn and vdn rows. (The tuned
studies' rows are not the sweep's points: they train other seeds and are evaluated on other
episodes, `bench.tuning`.)
Before a training job trains, `derive_result` looks through the finished runs of every study
beside it (`<out>/*/runs/*/*/result.json`) for one trained with the same config (all but its
directory) by the same training code (`code_hash`), whose final evaluation began at the same
seed with at least as many episodes and which ran every extra evaluation the job asks for, under
the same env changes. The job's result is then that run's, its evaluations cut to the job's
episode count: evaluations are seeded episode by episode with a deterministic policy, so the
first N episodes of a longer evaluation are what an evaluation of N episodes gives. The result
names the run it was taken from (`derived_from`).

Run the study with the widest evaluation first (`headline`: 200 episodes on three object sets)
to have the others derive from it.
"""
from __future__ import annotations

import glob
import json
import os

import numpy as np

from marl_arm.bench.jobs import RESULT_NAME, asked_config, comparable_config

DERIVED_FROM = "derived_from"  # result.json: the result.json, relative to <out>, it came from


def derive_result(job: dict, code_hash: str) -> dict | None:
    """The result of training job `job` taken from an equivalent finished run trained with code
    `code_hash`, or None when no run beside it is equivalent."""
    out = _out_of(job["run_dir"])
    wanted = {k: v for k, v in asked_config(job).items() if k != "out"}
    for path in sorted(glob.glob(os.path.join(out, "*", "runs", "*", "*", RESULT_NAME))):
        if os.path.dirname(os.path.abspath(path)) == os.path.abspath(job["run_dir"]):
            continue
        try:
            with open(path) as stream:
                source = json.load(stream)
        except (OSError, ValueError):
            continue  # an unreadable result is its own study's problem, not this job's
        if source.get("code_hash") != code_hash or DERIVED_FROM in source:
            continue
        if _comparable_stored(source.get("config")) != wanted:
            continue
        result = _cut(source, job)
        if result is not None:
            result[DERIVED_FROM] = os.path.relpath(path, out)
            result["config"] = {**source["config"], "out": job["run_dir"]}
            return result
    return None


def _out_of(run_dir: str) -> str:
    """`<out>` of `<out>/<study>/runs/<profile>/<job>`."""
    return os.path.dirname(os.path.dirname(os.path.dirname(os.path.dirname(
        os.path.abspath(run_dir)))))


def _comparable_stored(config: dict | None) -> dict | None:
    """`config` as `comparable_config` reads it, less its directory; None when unreadable."""
    if not isinstance(config, dict):
        return None
    try:
        stored = comparable_config(config)
    except (TypeError, ValueError):  # a field this code no longer has
        return None
    stored.pop("out")
    return stored


def _cut(source: dict, job: dict) -> dict | None:
    """`source`'s result with its final evaluations cut to `job`'s episodes; None when it has
    too few of them, began at another seed, or lacks one of the job's extra evaluations."""
    from marl_arm.atomic import json_safe

    episodes, first_seed = job["final_episodes"], job["train"]["eval_seed"]
    asked = json_safe(job.get("evaluations", {}))  # tuples as the JSON of the source has them
    ran = source.get("evaluations_asked", {})
    if any(name not in ran or ran[name] != overrides for name, overrides in asked.items()):
        return None
    evaluations = {}
    try:
        for name, stats in [("final", source["final"])] + [
                (name, source["evaluations"][name]) for name in asked]:
            cut = _first_episodes(stats, episodes, first_seed)
            if cut is None:
                return None
            evaluations[name] = cut
    except (KeyError, TypeError):  # a result missing what a finished one holds: train instead
        return None
    final = evaluations.pop("final")
    return {**source, "final": final, "evaluations": evaluations, "evaluations_asked": asked}


def _first_episodes(stats: dict, episodes: int, first_seed: int) -> dict | None:
    from marl_arm.evaluation import EpisodeStats

    if stats.get("first_seed") != first_seed or stats.get("episodes", 0) < episodes:
        return None
    cut = EpisodeStats(np.array(stats["episode_successes"][:episodes], dtype=bool),
                       np.array(stats["episode_steps"][:episodes]),
                       stats["seconds_per_task"] * episodes,
                       first_seed + np.arange(episodes))
    return {**stats, **cut.summary()}
