"""One unit of a study's work, runnable in this process, a child process or a Ray task.

A job is a plain, picklable dict: a training run (`kind="train"`: one row of a study, one seed)
or a baseline row (`kind="baseline"`: one controller on one env configuration). Running it
writes `result.json` in its directory, atomically, as its last act: a directory with that file is
finished and is never run again; one without it is resumed from its checkpoint, unless another
study's finished run is the same run (`marl_arm.bench.reuse`). The result records the
`code_hash` of the training code that trained it (`marl_arm.bench.freshness`), or `mixed:...`
when the run was resumed under other code than it started with. A finished job whose hash is
not its algorithm's current one is stale (`is_stale`); a job marked `rerun_stale` retrains it
from scratch, its old result kept aside (`result.stale.json`) until the new one is written, and
starts an unfinished run afresh whose checkpoint came from other code (resumed, it would finish
"mixed", stale on arrival). A result (and a checkpoint) records the commit it was trained at as
well: one of a commit this checkout does not descend from (a later one, another branch's, one
its history lacks) is another checkout's newer work, which `rerun_stale` keeps
(`is_retirable`), so an older checkout sharing the results folder does not undo it.
"""
from __future__ import annotations

import functools
import json
import os
import shutil

from marl_arm.bench.json_files import json_object

RESULT_NAME = "result.json"
STALE_RESULT_NAME = "result.stale.json"  # a stale result, kept while its job is retrained
STARTED_WITH_NAME = "code_hash.txt"  # the code hash and commit a run directory's first start ran


def result_path(job: dict) -> str:
    return os.path.join(job["run_dir"], RESULT_NAME)


def is_finished(job: dict) -> bool:
    return os.path.exists(result_path(job))


def is_stale(job: dict) -> bool:
    """Whether `job` finished with other training code than its algorithm's current code (or
    with none recorded): the runs a stale table names (`marl_arm.bench.freshness`)."""
    result = finished_result(job)
    return result is not None and trained_with_other_code(job, result)


def trained_with_other_code(job: dict, result: dict) -> bool:
    """Whether `job`'s `result` records other training code than its algorithm's current
    code, or none."""
    return result.get("code_hash") != process_code_hash(job_algo(job))


def is_retirable(job: dict) -> bool:
    """Whether `rerun_stale` retrains finished `job`: it is stale, and was trained at a commit
    this checkout descends from (or at none recorded: before commits were, or by a checkout
    without git). A stale result of any other commit is newer work than this checkout's, kept."""
    return is_stale(job) and stale_and_ahead(job) is None


def stale_and_ahead(job: dict) -> str | None:
    """The commit finished `job` was trained at where it is stale but not retirable (a commit
    this checkout does not descend from); None otherwise."""
    result = finished_result(job)
    if result is None or not trained_with_other_code(job, result):
        return None
    return result["commit"] if trained_ahead(result.get("commit")) else None


def trained_ahead(commit: str | None, root: str | None = None) -> bool:
    """Whether `commit` (a result's or a checkpoint's, `-dirty` or not) is one the checkout at
    `root` (default: this one) does not descend from: a later commit, another branch's, or one
    its history lacks. None (not recorded) is not."""
    return commit is not None and not _descends_from(commit.removesuffix("-dirty"), root)


def needs_running(job: dict, rerun_stale: bool = False) -> bool:
    """Whether running `job` trains (or evaluates) anything: it is unfinished (and not another
    checkout's run of newer code, `started_ahead`), or stale and `rerun_stale` asks for it to be
    trained again (`is_retirable`)."""
    if not is_finished(job):
        return started_ahead(job) is None
    return rerun_stale and is_retirable(job)


def started_ahead(job: dict) -> str | None:
    """The commit unfinished `job`'s checkpoint was started at, where that is a commit this
    checkout does not descend from and its code is not this checkout's (resumed here, the run
    would finish "mixed" with older code); None otherwise."""
    if is_finished(job):  # a finished run keeps its checkpoint and hash file
        return None
    started = _started_with(job)
    if (started is None or started[0] == process_code_hash(job_algo(job))
            or not trained_ahead(started[1])):
        return None
    return started[1]


def config_differences(job: dict) -> list[str]:
    """How what a training job's directory holds differs from what the job asks: its
    config (`["lr: 0.0003 there, 0.001 here", ...]`) and, once finished, its final
    evaluations' episodes and extra evaluations; empty when it holds nothing yet or the same.
    A field the stored config lacks was added to the code after it, and counts at its default
    (the behaviour before it existed)."""
    stored_config = _stored_config(job) if job["kind"] == "train" else None
    if stored_config is None:
        return []
    from marl_arm.atomic import json_safe

    try:
        stored = comparable_config(stored_config)
    except (TypeError, ValueError) as error:  # a field this code no longer has
        return [f"its stored config: {error}"]
    wanted = asked_config(job)
    differences = [f"{name}: {there!r} there, {here!r} here"
                   for name, there, here in _differences(stored, wanted) if name != "out"]
    if is_finished(job):
        result = read_result(job)
        # the evaluations' env changes where the result recorded them, else their names
        ran = result.get("evaluations_asked", sorted(result.get("evaluations", {})))
        wanted = json_safe(job.get("evaluations", {}))
        finals = (result["final"].get("episodes"), ran)
        asked = (job["final_episodes"],
                 wanted if "evaluations_asked" in result else sorted(wanted))
        if finals != asked:
            differences.append(f"final episodes and evaluations: {finals} there, {asked} here")
    return differences


def comparable_config(config: dict) -> dict:
    """A stored config (`TrainConfig.to_dict()`'s JSON) as this code reads it, its fields in
    JSON's types, with the defaults of fields added since; `TypeError` or `ValueError` when
    this code cannot read it."""
    from marl_arm.atomic import json_safe
    from marl_arm.trainers import TrainConfig

    return json_safe(TrainConfig.from_dict(config).to_dict())


def asked_config(job: dict) -> dict:
    """The config training job `job` asks for, as `comparable_config` gives a stored one."""
    from marl_arm.atomic import json_safe
    from marl_arm.trainers import TrainConfig

    return json_safe(TrainConfig.from_options(**job["train"], out=job["run_dir"]).to_dict())


def _stored_config(job: dict) -> dict | None:
    """The config a job's directory was trained with: its `config.json`, or, in a directory that
    holds only its `result.json` (as committed: checkpoints are not), the result's copy."""
    path = os.path.join(job["run_dir"], "config.json")
    if os.path.exists(path):
        with open(path) as stream:
            return json.load(stream)
    return read_result(job).get("config") if is_finished(job) else None


def _differences(stored: dict, wanted: dict, prefix: str = ""):
    for key, there in stored.items():
        if key not in wanted:
            continue
        here = wanted[key]
        if isinstance(there, dict) and isinstance(here, dict):
            yield from _differences(there, here, f"{prefix}{key}.")
        elif there != here:
            yield f"{prefix}{key}", there, here


def read_result(job: dict) -> dict:
    """`job`'s `result.json` (FileNotFoundError without one); one that is not JSON is named."""
    return read_result_file(result_path(job))


def read_result_file(path: str) -> dict:
    """A `result.json` (FileNotFoundError without one); one that is not a JSON object whose
    "final" is an object is named (ValueError)."""
    retrain = "move it aside and run the study again to retrain the run"
    with open(path) as stream:
        result = json_object(stream.read(), path, retrain)
    if not isinstance(result.get("final", {}), dict):
        raise ValueError(f"{path} must have an object as its 'final': {retrain}")
    return result


def finished_result(job: dict) -> dict | None:
    """`job`'s result, or None when it has none: not finished, or its result moved aside
    between a look and the read (another invocation's `--rerun-stale` retiring it)."""
    try:
        return read_result(job)
    except FileNotFoundError:
        return None


def run_job(job: dict, wait: bool = True) -> dict:
    """Run `job` to the end (resuming it if it was interrupted); returns its result.

    The job's directory is claimed first (`marl_arm.locks`), so a job is run by one process
    at a time; another invocation holding it makes this wait for it (and then find it
    finished), or, without `wait`, raise `DirectoryBusy` naming that process.
    """
    from marl_arm.locks import claim

    owner = claim(job["run_dir"], wait=wait)
    try:
        # checked under the claim: another invocation may have run it
        if job.get("rerun_stale") and is_retirable(job):
            _retire(job)
        elif job.get("rerun_stale") and not is_finished(job) and _started_with_other_code(job):
            _clear(job)  # resumed, its result would be "mixed", stale on arrival
        if is_finished(job):
            return read_result(job)
        from marl_arm.atomic import write_json_atomic

        result = None
        if job["kind"] == "train":  # a run another study trained the same way is not retrained
            from marl_arm.bench.reuse import derive_result

            result = derive_result(job, process_code_hash(job["train"]["algo"]))
        if result is not None:  # made here, from a run another checkout may have trained
            result["commit"] = process_commit()
        else:
            trained_with = _trained_with(job)
            result = {**(_train(job) if job["kind"] == "train" else _baseline(job)),
                      "code_hash": trained_with, "commit": process_commit()}
        write_json_atomic(result_path(job), result)
        stale = os.path.join(job["run_dir"], STALE_RESULT_NAME)
        if os.path.exists(stale):
            os.remove(stale)  # replaced
        return result
    finally:
        owner.release()


def _retire(job: dict) -> None:
    """Make stale `job`'s directory a fresh start: what its old training left removed
    (`_clear`: nothing of the old code is resumed), then, last, its result moved aside to
    `STALE_RESULT_NAME`. Killed midway, the directory is still finished and stale; killed
    after, it is a fresh start that has lost no result."""
    _clear(job)
    os.replace(result_path(job), os.path.join(job["run_dir"], STALE_RESULT_NAME))


def _started_with(job: dict) -> tuple[str, str | None] | None:
    """(code hash, commit or None) that `job`'s directory started with, where it holds a
    checkpoint to resume (None: the run starts afresh). The file's first line is the hash,
    its second the commit (absent where it was written before commits were)."""
    from marl_arm.trainers.checkpoint import has_checkpoint

    path = os.path.join(job["run_dir"], STARTED_WITH_NAME)
    if not (os.path.exists(path) and has_checkpoint(job["run_dir"])):
        return None
    with open(path) as stream:
        lines = stream.read().split() or [""]  # an empty file: other code than any
    return lines[0], (lines[1] if len(lines) > 1 else None)


def _started_with_other_code(job: dict) -> bool:
    """Whether unfinished `job` would resume from a checkpoint of other training code than
    its algorithm's current code, started at a commit this checkout descends from (one started
    ahead of it is another checkout's newer run, which `needs_running` leaves to that one)."""
    started = _started_with(job)
    return (started is not None and started[0] != process_code_hash(job_algo(job))
            and not trained_ahead(started[1]))


def _clear(job: dict) -> None:
    """Remove what training left in `job`'s directory (checkpoints, metrics, the hash it
    started with), keeping its result, a stale result and the claim."""
    from marl_arm.locks import LOCK_NAME

    for name in os.listdir(job["run_dir"]):
        if name in (RESULT_NAME, STALE_RESULT_NAME, LOCK_NAME):
            continue
        path = os.path.join(job["run_dir"], name)
        if os.path.isdir(path) and not os.path.islink(path):
            shutil.rmtree(path)
        else:
            os.remove(path)


@functools.lru_cache(maxsize=None)
def process_code_hash(algo: str | None) -> str:
    """`code_hash(algo)` as this process first read it: the files it imported then, not
    whatever a checkout put on disk since (a worker process runs many jobs)."""
    from marl_arm.provenance import code_hash

    return code_hash(algo)


@functools.lru_cache(maxsize=None)
def process_commit() -> str | None:
    """This checkout's commit (`provenance.git_commit`) as this process first read it."""
    from marl_arm.provenance import git_commit

    return git_commit()


@functools.lru_cache(maxsize=None)
def _descends_from(commit: str, root: str | None = None) -> bool:
    """Whether the code this process runs is at `commit` or at a later commit of its line:
    this checkout's commit as the process first read it (`process_commit`; with `root`, the
    checkout there as it is now), not wherever a checkout moved since. False for a commit the
    history lacks; True where there is no git to ask (nothing can be judged newer there)."""
    import subprocess

    from marl_arm.provenance import REPO_ROOT, git_commit

    here = git_commit(root) if root else process_commit()
    if here is None:  # not a git checkout, or no git installed
        return True
    try:
        answer = subprocess.run(["git", "merge-base", "--is-ancestor", commit,
                                 here.removesuffix("-dirty")], cwd=root or REPO_ROOT,
                                capture_output=True).returncode
    except OSError:
        return True
    return answer == 0


def job_algo(job: dict) -> str | None:
    """The algorithm `job` trains; None for a baseline (its code is the shared code alone)."""
    return job["train"]["algo"] if job["kind"] == "train" else None


def _trained_with(job: dict) -> str:
    """The code hash a job's result records: this process's, or "mixed:..." when the run was
    started under other code and resumed (its checkpoint came from that code). A directory
    without a checkpoint starts afresh, whatever hash an earlier start left in it."""
    from marl_arm.atomic import write_text_atomic

    current = process_code_hash(job_algo(job))
    started = _started_with(job)
    if started is None:
        write_text_atomic(os.path.join(job["run_dir"], STARTED_WITH_NAME),
                          f"{current}\n{process_commit() or ''}\n")
        return current
    return current if started[0] == current else f"mixed:{started[0][:12]}+{current[:12]}"


def _train(job: dict) -> dict:
    from marl_arm.models import parameter_count, parameter_megabytes
    from marl_arm.trainers import TrainConfig, Trainer
    from marl_arm.trainers.metrics import read_metrics
    from marl_arm.trainers.trainer import evaluate_agent

    config = TrainConfig.from_options(**job["train"], out=job["run_dir"])
    trainer = Trainer(config, resume=True)
    trainer.run()
    final = evaluate_agent(trainer.agent, config, job["final_episodes"], trainer.eval_env)
    evaluations = {name: final if config.env.replace(**overrides) == config.env else
                   _evaluate_elsewhere(trainer.agent, config, overrides, job["final_episodes"])
                   for name, overrides in job.get("evaluations", {}).items()}
    curve = [row for row in read_metrics(config.out) if row["kind"] == "eval"]
    return {"final": final, "evaluations": evaluations,
            "evaluations_asked": dict(job.get("evaluations", {})), "curve": curve,
            "frames": trainer.counters["frames"],
            "train_wall_s": trainer.counters["wall_s"],
            "parameters": parameter_count(trainer.agent.policy),
            "megabytes": parameter_megabytes(trainer.agent.policy),
            "config": config.to_dict()}


def _evaluate_elsewhere(agent, config, overrides: dict, episodes: int) -> dict:
    """`agent`'s final evaluation in the training env changed by `overrides` (env keywords)."""
    from marl_arm.envs.arm_grasp import ArmGraspEnv
    from marl_arm.trainers.trainer import evaluate_agent

    env = ArmGraspEnv(**vars(config.env.replace(**overrides)))
    try:
        return evaluate_agent(agent, config, episodes, env)
    finally:
        env.close()


def _baseline(job: dict) -> dict:
    from baselines import POLICIES, evaluate_policy
    from marl_arm.envs.arm_grasp import ArmGraspEnv

    env = ArmGraspEnv(obs_type="state", **job["env"])
    first = job["first_seed"]
    stats = evaluate_policy(POLICIES[job["controller"]](), env,
                            range(first, first + job["episodes"]))
    env.close()
    return {"final": stats.summary()}
