"""`marl-arm bench STUDY --plan`: what a study would run, and about how long it would take.

Runs that another study's finished runs already hold (`bench/reuse.py`: same config, training
code and evaluation seeds) are counted apart: they are taken, not trained. The estimate
divides each other unfinished run's frames by the training frames per second that finished
runs of the same learner (algorithm and minibatch size) in the same setting (observation,
model, precision, camera switches) measured (each `result.json` under `<out>/*/runs/`, else
under the repository's `results/`: its frames over its training wall clock; the median over
runs, those trained with the current code where there are any), so it speaks for the machine
those runs were trained on, leaves out the final evaluations, and counts a study's runs as they
land, before its table is written. A learner not yet measured in a setting is estimated from
its rate in another and the ratio of the two settings' rates for a learner measured in both;
one with neither is named as such, not guessed.
"""
from __future__ import annotations

import functools
import glob
import os
from collections import defaultdict
from typing import NamedTuple

import numpy as np

from marl_arm.bench.jobs import (
    RESULT_NAME,
    needs_running,
    process_code_hash,
    read_result_file,
)
from marl_arm.bench.reuse import DERIVED_FROM, derive_result
from marl_arm.bench.tuning import COMMITTED_RESULTS

# What a run's speed depends on most: the learner at its minibatch size (on pixels the update's
# arithmetic scales with it), and the setting (observation, model, precision, and the image's
# extra channels: a second render for the wrist camera) it trains in.
LEARNER_FIELDS = ("algo", "batch_size")
SETTING_FIELDS = ("obs_type", "model", "precision", "rgbd", "wrist_camera")
# the setting's switches, named in the plan only where set
_SWITCH_NAMES = {"rgbd": "depth", "wrist_camera": "wrist camera"}


def _key(train: dict) -> tuple:
    """(learner, setting): `LEARNER_FIELDS` and `SETTING_FIELDS` of a run's flat training
    options, a missing one at `TrainConfig`'s default."""
    defaults = _training_defaults()
    return tuple(tuple(train.get(field, defaults[field]) for field in fields)
                 for fields in (LEARNER_FIELDS, SETTING_FIELDS))


@functools.cache
def _training_defaults() -> dict:
    from marl_arm.trainers import TrainConfig

    return TrainConfig().to_options()


def _describe_learner(learner: tuple) -> str:
    """"dqn at batch 64"."""
    algo, batch_size = learner
    return f"{algo} at batch {batch_size}"


def _describe_setting(setting: tuple) -> str:
    """"pixels, cnn, float32", with "depth" and "wrist camera" after it where set."""
    return ", ".join(_SWITCH_NAMES[field] if field in _SWITCH_NAMES else str(value)
                     for field, value in zip(SETTING_FIELDS, setting)
                     if field not in _SWITCH_NAMES or value)


def _describe(key: tuple) -> str:
    """`_key` as the plan prints it: "dqn at batch 64, pixels_proprio, cnn, float32"."""
    learner, setting = key
    return f"{_describe_learner(learner)}, {_describe_setting(setting)}"


class Rate(NamedTuple):
    """What the finished runs of one `_key` measured."""

    frames_per_s: float  # the median over the runs
    runs: int
    current: bool  # the runs were trained with their algorithm's current code


def measured_rates(out: str) -> dict[tuple, Rate]:
    """`_key` -> its `Rate` over the finished runs under `out`
    (`<out>/<study>/runs/<profile>/<run>/result.json`; a result taken from another study's run
    counts once, as that run). Where some runs of a key were trained with their algorithm's
    current code, only theirs count: a rate measured under older trainers does not say what
    the current ones cost."""
    rates: dict = defaultdict(lambda: {True: [], False: []})  # key -> current? -> frames/s
    pattern = os.path.join(out, "*", "runs", "*", "*", RESULT_NAME)
    for path in sorted(glob.glob(pattern)):
        try:
            result = read_result_file(path)
        except FileNotFoundError:  # moved aside by another invocation's --rerun-stale
            continue
        if result.get("train_wall_s") and "config" in result and DERIVED_FROM not in result:
            options = _flat_options(result["config"])
            current = result.get("code_hash") == process_code_hash(options["algo"])
            rates[_key(options)][current].append(result["frames"] / result["train_wall_s"])
    measured = {}
    for key, by_code in rates.items():
        current = bool(by_code[True])
        values = by_code[current]
        measured[key] = Rate(float(np.median(values)), len(values), current)
    return measured


def _flat_options(config: dict) -> dict:
    """A run's recorded config (`TrainConfig.to_dict()`) as flat options, read as recorded:
    a field since retired does not make an old run unreadable."""
    nested = {k: v for k, v in config.items() if k not in ("env", "algorithm")}
    return {**config.get("algorithm", {}), **config.get("env", {}), **nested}


def _rate(key: tuple, rates: dict) -> tuple[float | None, str]:
    """Training frames/s for `key` and how it was found: measured, or, for a learner not yet
    measured in this setting, its rate in a setting it was measured in times the ratio of the
    two settings' rates for another learner measured in both (the pair with the most runs
    behind it); (None, "") when neither exists. A learner is an algorithm at one batch size:
    no rate is carried from one batch size to another."""
    if key in rates:
        rate = rates[key]
        older = "" if rate.current else ", trained with older code"
        return rate.frames_per_s, f"measured over {rate.runs} committed runs{older}"
    learner, setting = key
    references = sorted({measured[0] for measured in rates} - {learner})
    candidates = []
    for (other_learner, other_setting), (own_rate, own_runs, _) in rates.items():
        if other_learner != learner:
            continue
        for reference in references:
            there = rates.get((reference, setting))
            here = rates.get((reference, other_setting))
            if there and here and here[0] > 0:
                candidates.append((min(own_runs, there[1], here[1]),
                                   own_rate * there[0] / here[0], reference, other_setting))
    if not candidates:
        return None, ""
    _, rate, reference, other_setting = max(candidates, key=lambda c: c[0])
    return rate, (f"estimated (its {_describe_setting(other_setting)} rate times "
                  f"{_describe_learner(reference)}'s ratio between the two settings)")


def plan_summary(study: str, jobs: list[dict], profile: str, out: str,
                 rerun_stale: bool = False) -> str:
    """Lines saying how many runs and frames `jobs` hold, per learner and observation, and the
    hours they would take at the measured rates (stale finished runs counted as to train under
    `rerun_stale`)."""
    trained = [job for job in jobs if job["kind"] == "train"]
    unfinished = [job for job in trained if needs_running(job, rerun_stale)]
    left = [job for job in unfinished
            if derive_result(job, process_code_hash(job["train"]["algo"])) is None]
    taken = len(unfinished) - len(left)
    groups: dict = defaultdict(list)
    for job in left:
        groups[_key(job["train"])].append(job["train"]["frames"])
    # this --out's measurements first, the committed ones where it has none or only older code's
    rates = measured_rates(COMMITTED_RESULTS)
    for key, rate in measured_rates(out).items():
        if rate.current or not rates.get(key, rate).current:
            rates[key] = rate
    lines = [f"{study} ({profile}): {len(left)} of {len(trained)} training runs to train "
             f"({sum(sum(f) for f in groups.values()):,} frames; a run in flight counted whole)"
             + (f", {taken} more taken from other studies' finished runs" if taken else "")
             + f", and {len(jobs) - len(trained)} baseline evaluations"]
    hours, unknown = 0.0, []
    for key, frames in groups.items():
        name = _describe(key)
        rate, how = _rate(key, rates)
        if rate:
            hours += sum(frames) / rate / 3600
            speed = f"{rate:.1f} frames/s {how}: about {sum(frames) / rate / 3600:.1f} h"
        else:
            unknown.append(name)
            speed = "no committed run measured its speed"
        lines.append(f"  {name}: {len(frames)} runs, {sum(frames):,} frames; {speed}")
    if unknown and len(unknown) == len(groups):
        lines.append("  total: no estimate: no finished run measured the speed of any of these")
        return "\n".join(lines)
    total = f"about {hours:.1f} h in one process" + (
        " for the measured part" if unknown else "")
    lines.append(f"  total: {total}; with --workers K about that over K where the machine has "
                 f"K free cores (measured rates are this machine's, at the load they ran under)")
    return "\n".join(lines)
