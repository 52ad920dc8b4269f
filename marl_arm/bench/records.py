"""`runs.jsonl`: one row per run and evaluation point; every table and plot is computed from it.

Row kinds:
- `"eval"`: a training run's evaluation during training (its learning curve);
- `"final"`: a training run's final held-out evaluation, with its model size and wall clock;
- `"baseline"`: a reference controller's evaluation.

Every row carries `study`, `label` (the table row), `seed`, `columns` (what the row is) and the
evaluation's `frames`, `wall_s`, `success_rate`, `mean_success_steps`, `episodes`,
`first_seed` and per-episode `episode_successes` / `episode_steps`; a missing number (steps
per success when nothing succeeded) is `null` (files written before this rule hold `NaN`).
A `"final"` row's `evaluations` holds the same fields for each extra final evaluation of its
run (`Study.evaluations`: name -> fields). `"final"` and `"baseline"` rows carry the
`code_hash` of the training code that produced them (`null` in runs finished before results
recorded it).
"""
from __future__ import annotations

import json
import os

from marl_arm.atomic import json_safe, write_text_atomic
from marl_arm.bench.jobs import finished_result
from marl_arm.bench.json_files import json_object

RUNS_NAME = "runs.jsonl"
PARTIAL_RUNS_NAME = "runs.partial.jsonl"  # the rows so far of an invocation in flight
EVAL_FIELDS = ("success_rate", "mean_success_steps", "episodes", "first_seed",
               "seconds_per_task", "policy_ms_per_step", "episode_successes", "episode_steps")


def job_rows(job: dict, result: dict) -> list[dict]:
    """The `runs.jsonl` rows of one finished job."""
    base = {"study": job["study"], "label": job["label"], "seed": job["seed"],
            "columns": job["columns"], "paper": job["paper"]}
    final = {**{k: result["final"].get(k) for k in EVAL_FIELDS},
             "code_hash": result.get("code_hash")}  # None: finished before runs recorded it
    if job["kind"] == "baseline":
        return [{**base, "kind": "baseline", "frames": 0, "wall_s": 0.0, **final}]
    rows = [{**base, "kind": "eval", "frames": point["frames"], "wall_s": point["wall_s"],
             **{k: point.get(k) for k in EVAL_FIELDS}} for point in result["curve"]]
    rows.append({**base, "kind": "final", "frames": result["frames"],
                 "wall_s": result["train_wall_s"], **final,
                 "parameters": result["parameters"], "megabytes": result["megabytes"],
                 "algo": result["config"]["algo"],
                 "num_joints": result["config"]["env"]["num_joints"],
                 "evaluations": {name: {k: stats.get(k) for k in EVAL_FIELDS}
                                 for name, stats in result.get("evaluations", {}).items()}})
    return rows


def write_runs(study_dir: str, jobs: list[dict], name: str = RUNS_NAME) -> str:
    """Rewrite `study_dir/<name>` from the finished `jobs` (atomically); returns its path."""
    lines = []
    for job, result in ((job, finished_result(job)) for job in jobs):
        if result is not None:
            lines += [json.dumps(json_safe(row), sort_keys=True, allow_nan=False)
                      for row in job_rows(job, result)]
    path = os.path.join(study_dir, name)
    write_text_atomic(path, "".join(line + "\n" for line in lines))
    return path


def read_runs(study_dir: str) -> list[dict]:
    """The rows of `study_dir/runs.jsonl`."""
    path = os.path.join(study_dir, RUNS_NAME)
    if not os.path.exists(path):
        raise FileNotFoundError(f"no {RUNS_NAME} in {study_dir}: run `marl-arm bench` first")
    rows = []
    with open(path) as stream:
        for number, line in enumerate(stream, 1):
            if not line.strip():
                continue
            rows.append(json_object(line, f"{path} line {number}"))
    return rows


def to_marl_eval(rows: list[dict], environment: str = "marl_arm") -> dict:
    """marl-eval's raw-data layout: env -> task -> algorithm -> run -> step_k / absolute_metrics.

    The task is the study, the algorithm the table row's label, a run one seed; each evaluation
    point is a `step_k` with `step_count` (frames) and per-episode `success` and `steps` lists;
    the final evaluation is `absolute_metrics`.
    """
    layout: dict = {}
    for row in rows:
        if row["kind"] == "baseline":
            continue
        run = (layout.setdefault(environment, {}).setdefault(row["study"], {})
               .setdefault(row["label"], {}).setdefault(f"seed_{row['seed']}", {}))
        metrics = {"success": row["episode_successes"], "steps": row["episode_steps"]}
        if row["kind"] == "final":
            run["absolute_metrics"] = metrics
        else:
            step = sum(1 for key in run if key.startswith("step_"))
            run[f"step_{step}"] = {"step_count": row["frames"], **metrics}
    return layout
