"""A study's report: `table.md`, `table.csv`, `plots/`, `marl_eval.json`, `meta.json` and the
study's own exports (the sweep's `picks.json`).

`write_report` is called by the runner after the jobs; `regenerate` (`marl-arm plot STUDY`)
redraws the table and plots of a finished study from its `runs.jsonl` and `meta.json` alone.
"""
from __future__ import annotations

import os

from marl_arm.atomic import json_safe, write_json_atomic, write_text_atomic
from marl_arm.bench.freshness import passed_over_changes, split_superseded, stale_reason
from marl_arm.bench.json_files import EDITED, json_object
from marl_arm.bench.records import RUNS_NAME, read_runs, to_marl_eval
from marl_arm.bench.studies import get_study
from marl_arm.bench.study import HELD_OUT_SEED
from marl_arm.bench.tables import build_table, group_rows, table_csv, table_markdown

META_NAME = "meta.json"


def write_report(study_name: str, profile: str, jobs: list[dict], study_dir: str,
                 command: str, origin: dict, execution: dict) -> dict:
    """Write meta.json for this invocation, then the table and plots; returns the meta.

    `origin` is `provenance()` taken when the invocation started: the code its runs used. An
    earlier invocation of the same declaration (profile, budget and rows: one that was
    interrupted, say) stays in `invocations`, unless this one ran every job of the table, and
    the top-level provenance is that of the first invocation that trained.
    """
    study = get_study(study_name)
    budget = study.budget(profile)
    trained = [job for job in jobs if job["kind"] == "train"]
    budget_record = {"train": budget.train, "final_episodes": budget.final_episodes,
                     "baseline_episodes": budget.baseline_episodes}
    rows = {job["label"]: {k: v for k, v in job["train"].items() if k != "seed"}
            for job in trained}
    invocation = {"command": command, "execution": execution, **origin}
    # an invocation that ran every job of the table (the earlier runs were lost, or never
    # landed) leaves nothing of the earlier ones in it
    ran_everything = execution.get("jobs_run_this_invocation") == len(jobs)
    earlier, superseded = ([], []) if ran_everything else _previous_invocations(
        os.path.join(study_dir, META_NAME), profile, budget_record, rows)
    standing, retrained = split_superseded(earlier, _run_hashes(jobs))
    history, superseded = standing + [invocation], superseded + retrained
    first = next((i for i in history if i["execution"].get("jobs_run_this_invocation", 1)),
                 invocation)
    meta = {"study": study_name, "title": study.title, "profile": profile, "command": command,
            "seeds": sorted({job["seed"] for job in trained}),
            "evaluation_seeds": f"{study.eval_seed} onwards (training seeds are below "
                                f"{HELD_OUT_SEED})",
            "budget": budget_record, "rows": rows,
            "jobs": len(jobs), "unfinished_runs": _unfinished_runs(jobs),
            "execution": execution, "invocations": history,
            "superseded_invocations": superseded,
            **{k: first.get(k) for k in origin}}  # an older meta may lack a field (code_hash)
    write_json_atomic(os.path.join(study_dir, META_NAME), meta)
    regenerate(study_dir)
    return meta


def _unfinished_runs(jobs: list[dict]) -> list[dict]:
    """The training runs of `jobs` without a result, each with why: the error its
    `metrics.jsonl` ended on (a diverged loss), or that it has not finished."""
    from marl_arm.bench.jobs import is_finished
    from marl_arm.trainers.metrics import read_metrics

    unfinished = []
    for job in jobs:
        if job["kind"] != "train" or is_finished(job):
            continue
        try:
            last = read_metrics(job["run_dir"])[-1]
        except (OSError, IndexError, ValueError):  # never started, or an unreadable log
            last = {}
        unfinished.append({"label": job["label"], "seed": job["seed"],
                           "reason": last.get("error", "not finished")})
    return unfinished


def _previous_invocations(meta_path: str, profile: str, budget: dict,
                          rows: dict) -> tuple[list[dict], list[dict]]:
    """The invocations an earlier `meta.json` records, where they trained the same study: its
    profile and budget, and the same config for every row both declare (at least one); and
    those it records as superseded. A study redeclared since (another budget, a row changed)
    starts its history anew: the earlier runs are not in its table, and their commit is not
    its provenance."""
    if not os.path.exists(meta_path):
        return [], []
    meta = read_meta(meta_path)
    if meta.get("profile") != profile:
        return [], []
    earlier_rows = meta.get("rows", {})
    shared = set(earlier_rows) & set(rows)
    if (json_safe(meta.get("budget")) != json_safe(budget) or not shared
            or any(json_safe(earlier_rows[label]) != json_safe(rows[label])
                   for label in shared)):
        return [], []
    if "invocations" in meta:
        return meta["invocations"], meta.get("superseded_invocations", [])
    # a meta.json written before the history was kept describes one invocation at top level
    return [{key: meta[key] for key in ("command", "execution", "machine", "versions",
                                        "git_commit", "utc") if key in meta}], []


def _run_hashes(jobs: list[dict]) -> list[tuple[str | None, str | None]]:
    """(algo, or None for a baseline; the code hash its result recorded) of each finished job."""
    from marl_arm.bench.jobs import finished_result, job_algo

    results = ((job, finished_result(job)) for job in jobs)
    return [(job_algo(job), result.get("code_hash"))
            for job, result in results if result is not None]


def _commits(meta: dict) -> str:
    """The commits of the invocations that wrote the study (a study resumed across sessions
    has several; one that trained nothing names its commit too), or the one of a meta.json
    written before the history was kept."""
    commits = list(dict.fromkeys(invocation["git_commit"] for invocation
                                 in meta.get("invocations", ()) if invocation.get("git_commit")))
    commits = commits or [meta.get("git_commit")]
    superseded = len(meta.get("superseded_invocations", ()))
    retrained_note = (f" (and {superseded} earlier invocations whose runs have all been "
                      f"retrained since, in `meta.json`)" if superseded else "")
    if len(commits) == 1:
        return f"commit `{commits[0]}`{retrained_note}"
    return (f"{len(meta['invocations'])} invocations at commits "
            + ", ".join(f"`{commit}`" for commit in commits) + retrained_note)


def _frames_text(meta: dict) -> str:
    """The frames per run the header names: the budget's, and the rows that declare others."""
    frames = meta["budget"]["train"].get("frames")  # None: the rows set their own
    if not frames:
        return "each row's frames"
    others: dict = {}
    for label, train in meta.get("rows", {}).items():
        if train.get("frames", frames) != frames:
            others.setdefault(train["frames"], []).append(label)
    return f"{frames} frames per run" + "".join(
        f", {count} for {', '.join(labels)}" for count, labels in others.items())


def read_meta(meta_path: str) -> dict:
    """A study's `meta.json`; one that is not a JSON object is named (ValueError)."""
    with open(meta_path) as stream:
        return json_object(stream.read(), meta_path)


def regenerate(study_dir: str) -> dict:
    """Recompute the table, plots and marl-eval export of `study_dir` from its files."""
    meta_path = os.path.join(study_dir, META_NAME)
    if not os.path.exists(meta_path):
        raise FileNotFoundError(f"no {META_NAME} in {study_dir}: run `marl-arm bench` first")
    meta = read_meta(meta_path)
    rows = read_runs(study_dir)
    if not rows:
        raise ValueError(f"{os.path.join(study_dir, RUNS_NAME)} holds no runs, nothing to "
                         f"redraw: {EDITED}")
    try:  # a field the file lacks is named, as the file is
        study = get_study(meta["study"])
        budget = _frames_text(meta)
        header = (f"# {meta['title']}\n\n`{meta['command']}` (profile `{meta['profile']}`, "
                  f"seeds {meta['seeds']}, {budget}), "
                  f"{_commits(meta)}, {meta['utc']}, {meta['machine']['cpu']} "
                  f"({meta['machine']['usable_cores']} cores), torch "
                  f"{meta['versions']['torch']}, torchrl {meta['versions']['torchrl']}. "
                  f"Budgets and configs: `meta.json`; "
                  f"every number below is computed from `runs.jsonl`.\n\n")
    except (KeyError, TypeError) as error:
        what = (f"lacks the field {error}" if isinstance(error, KeyError)
                else f"has a field of another type than the table's header needs ({error})")
        raise ValueError(f"{meta_path} {what}: {EDITED}") from error
    try:
        table = build_table(study, rows)
    except KeyError as error:
        raise ValueError(f"a row of {os.path.join(study_dir, RUNS_NAME)} lacks the field "
                         f"{error}: {EDITED}") from error
    stale = stale_reason(meta, rows)
    if stale:
        header += f"**Stale** (as of this table's last redraw): {stale}.\n\n"
    elif rows:
        header += ("**Current** (as of this table's last redraw): every run was trained with "
                   "the current training code of its algorithm (the `code_hash` it records), "
                   "and every commit named above has this checkout's code in the training "
                   "files its runs execute.")
        for commit, changed in passed_over_changes(meta, rows):
            header += (f" Commit {commit[:12]}'s training code differs from this checkout's "
                       f"in {', '.join(changed)} only, which none of its runs executes: by a rule "
                       f"that counts every training file, this table would be stale.")
        header += "\n\n"
    unfinished = meta.get("unfinished_runs")
    if unfinished:
        header += ("**Not in this table**: " + "; ".join(
            f"{run['label']} seed {run['seed']} ({run['reason']})" for run in unfinished)
            + ". The rows aggregate the runs that finished; the same command retries these "
              "(from their last checkpoint, if any; a seeded divergence comes back).\n\n")
    write_text_atomic(os.path.join(study_dir, "table.md"), header + table_markdown(table))
    write_text_atomic(os.path.join(study_dir, "table.csv"), table_csv(table))
    write_json_atomic(os.path.join(study_dir, "marl_eval.json"), to_marl_eval(rows))
    groups = group_rows(rows)
    for name, make in study.exports:
        write_json_atomic(os.path.join(study_dir, name), make(groups))
    for name, draw in study.plots:
        draw(groups, table, meta["title"], os.path.join(study_dir, "plots", name))
    return {"table": table, "meta": meta}
