"""Run a study: plan its jobs, run the unfinished ones, and write its results.

    results/<study>/
        runs/<profile>/<job>/   one directory per job: config, metrics, checkpoint, result.json
                            (git keeps result.json only: a study resumes from what landed)
        runs.jsonl          one row per run and evaluation point (written with the table;
                            runs.partial.jsonl holds the rows so far while a study runs)
        meta.json           profile, seeds, budgets, machine, versions, git commit
        table.md, table.csv, plots/*.png, marl_eval.json

Jobs run in this process (`workers=1`), in `workers` local processes, or as Ray tasks when a
Ray address is given. A study started again skips finished jobs and resumes the one that was
in flight from its checkpoint; every file is written atomically. A run that stops on a
non-finite loss does not stop the others: the table is written without it, says so, and the
invocation then fails with `RunsDiverged`.
"""
from __future__ import annotations

import functools
import os
import sys
import time
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass

from tqdm import tqdm

from marl_arm.bench.jobs import (
    config_differences,
    is_finished,
    is_retirable,
    needs_running,
    process_code_hash,
    process_commit,
    run_job,
    stale_and_ahead,
    started_ahead,
)
from marl_arm.bench.records import PARTIAL_RUNS_NAME, write_runs
from marl_arm.bench.report import META_NAME, read_meta, write_report
from marl_arm.bench.studies import STUDIES, check_profile, get_study
from marl_arm.bench.tuning import TUNED_FIRST_SEED, TUNED_PROFILES, read_picks
from marl_arm.locks import DirectoryBusy, claim
from marl_arm.provenance import provenance
from marl_arm.trainers.config import shared_options_for
from marl_arm.trainers.trainer import TrainingDiverged

BASELINES = ("random", "preset", "scripted")


class RunsDiverged(TrainingDiverged):
    """Runs of a study stopped on a non-finite loss; its table was written without them."""


class WorkerDied(ChildProcessError):
    """A `--workers` process ended abruptly (killed, or out of memory) while it ran a job."""


@dataclass(frozen=True)
class BenchOptions:
    """The `marl-arm bench` options, validated before any work starts."""

    study: str
    profile: str = "quick"
    seeds: int | None = None
    workers: int = 1
    ray_address: str | None = None
    out: str = "results"
    rows: tuple[str, ...] | None = None  # row labels to run (None: every row)
    rerun_stale: bool = False  # retrain finished runs trained with other code than today's

    def __post_init__(self):
        if self.study != "all":
            get_study(self.study, all_too=True)
        check_profile(self.profile)
        if self.rows is not None:
            if self.study == "all":
                raise ValueError("rows picks rows of one study, not of 'all'")
            labels = [spec.label for spec in get_study(self.study).rows(self.profile)]
            unknown = [row for row in self.rows if row not in labels]
            if unknown or not self.rows:
                raise ValueError(f"rows must be labels of {self.study}'s rows {labels}, got "
                                 f"{list(self.rows)}")
        if self.seeds is not None and (isinstance(self.seeds, bool) or self.seeds < 1):
            raise ValueError(f"seeds must be a positive integer, got {self.seeds!r}")
        if isinstance(self.workers, bool) or not isinstance(self.workers, int) or \
                self.workers < 1:
            raise ValueError(f"workers must be a positive integer, got {self.workers!r}")
        if self.ray_address is not None:
            if not _is_ray_address(self.ray_address):
                raise ValueError(f"ray_address must be 'local', 'auto' or a cluster's "
                                 f"[ray://]HOST:PORT, got {self.ray_address!r}")
            if self.workers != 1:
                raise ValueError(f"workers (local processes) and ray_address (Ray tasks) "
                                 f"exclude each other: pass one, got workers={self.workers} "
                                 f"with ray_address={self.ray_address!r}")

    def studies(self) -> list[str]:
        return list(STUDIES) if self.study == "all" else [self.study]


def _is_ray_address(address: str) -> bool:
    """Whether `address` is one `ray.init` takes: 'local' (a cluster started here), 'auto'
    (the one running here), or HOST:PORT with or without the `ray://` client prefix."""
    if address in ("local", "auto"):
        return True
    host, _, port = address.removeprefix("ray://").rpartition(":")
    return bool(host) and not any(c.isspace() for c in host) and port.isdigit()


def plan_jobs(study_name: str, profile: str, seeds: int | None, out: str,
              rows: tuple[str, ...] | None = None, strict_picks: bool = False) -> list[dict]:
    """Every job of a study under a profile: each row once per seed, seed by seed (only the
    rows labelled `rows`, when given), then the baselines, on the env config of the learned rows
    (`Study.baseline_envs`). A tuned study's rows on state train with the sweep's picks for
    their algorithm, over the budget's fields and under the row's own, at seeds from
    `TUNED_FIRST_SEED` (`bench.tuning`); `strict_picks` refuses unsound picks (`read_picks`).
    Every other row trains seeds from 0."""
    study = get_study(study_name)
    budget = study.budget(profile)
    seeds = budget.seeds if seeds is None else seeds
    runs_dir = os.path.join(out, study_name, "runs", profile)
    specs = [spec for spec in study.rows(profile) if rows is None or spec.label in rows]
    # the sweep tunes the state task: rows on pixels keep their own recipe
    tuned = [spec for spec in specs if study.tuned and profile in TUNED_PROFILES
             and {**budget.train, **spec.train}.get("obs_type", "state") == "state"]
    picks = read_picks(out, study_name, list(dict.fromkeys(s.train["algo"] for s in tuned)),
                       strict=strict_picks) if tuned else {}
    jobs = []
    # seed by seed: an interrupted study has every row at some seeds, not some rows at all of
    # them, and runs trained side by side (`workers`) share the machine's load across rows
    for k in range(seeds):
        for spec in specs:
            seed = k + (TUNED_FIRST_SEED if spec in tuned else 0)
            algo = spec.train["algo"]
            name = f"{_slug(spec.label)}-seed{seed}"
            jobs.append({"kind": "train", "study": study_name, "label": spec.label,
                         "seed": seed, "columns": spec.columns, "paper": spec.paper,
                         "train": {**shared_options_for(algo, budget.train),
                                   **(picks.get(algo, {}) if spec in tuned else {}),
                                   **spec.train, "seed": seed,
                                   "eval_seed": study.eval_seed},
                         "final_episodes": budget.final_episodes,
                         "evaluations": dict(study.evaluations),
                         "run_dir": os.path.join(runs_dir, name)})
    for columns, env in study.baseline_envs(profile):
        for controller in BASELINES:
            name = "baseline-" + _slug(controller + "".join(f"-{k}{v}" for k, v in columns.items()))
            jobs.append({"kind": "baseline", "study": study_name, "label": controller,
                         "seed": 0, "columns": columns, "paper": {}, "controller": controller,
                         "env": env,
                         "episodes": budget.baseline_episodes, "first_seed": study.eval_seed,
                         "run_dir": os.path.join(runs_dir, name)})
    return jobs


def _slug(text: str) -> str:
    return "".join(c if c.isalnum() or c in "-=" else "_" for c in text).replace("=", "")


def run_study(study_name: str, options: BenchOptions, command: str) -> dict:
    """Run every unfinished job of a study, then write its runs, table, plots and meta."""
    jobs = plan_jobs(study_name, options.profile, options.seeds, options.out, options.rows,
                     strict_picks=True)
    _refuse_changed_configs(jobs, options.rerun_stale)
    study_dir = os.path.join(options.out, study_name)
    _refuse_another_profiles_folder(study_dir, options.profile)
    os.makedirs(study_dir, exist_ok=True)
    # every pending job carries the flag: one another invocation finishes with other code
    # while this one waits for it is retrained too, once this one holds it
    pending = [{**job, "rerun_stale": options.rerun_stale}
               for job in jobs if needs_running(job, options.rerun_stale)]
    for algo in {job["train"]["algo"] for job in pending if job["kind"] == "train"} | {None}:
        process_code_hash(algo)  # the code as it is now, not as a later checkout leaves it
    process_commit()
    _say_kept(jobs, options.rerun_stale)
    bar = tqdm(total=len(jobs), initial=len(jobs) - len(pending), unit="run",
               desc=f"{study_name} ({options.profile})", dynamic_ncols=True, position=0)
    started, origin = time.perf_counter(), provenance()  # the code and machine the runs use
    waited_for: list[dict] = []
    diverged: list[tuple[dict, TrainingDiverged]] = []
    try:
        for job, failure in _execute(pending, options, waited_for):
            bar.update(1)
            if failure is None:
                write_runs(study_dir, jobs, PARTIAL_RUNS_NAME)
            else:
                diverged.append((job, failure))
                tqdm.write(f"marl-arm bench: {failure}; the study goes on without this run",
                           file=sys.stderr)
    finally:
        bar.close()  # an error is then printed below the bars, on a line of its own
    derived = sum(1 for job in pending if job not in waited_for and _was_derived(job))
    # two invocations sharing the study write its files one after the other (meta.json keeps
    # the history of invocations, read and rewritten)
    report_claim = claim(os.path.join(study_dir, "runs"), wait=True, name="report.lock")
    try:
        meta = _write_study_files(study_name, options, _table_jobs(study_name, options, jobs),
                                  study_dir, command, origin, {
            "jobs_run_this_invocation": len(pending) - len(waited_for) - derived
                                        - len(diverged),
            "jobs_taken_from_other_studies": derived,
            "seconds_this_invocation": round(time.perf_counter() - started, 1)})
    finally:
        report_claim.release()
    if diverged:
        runs = ", ".join(f"{job['label']!r} seed {job['seed']}" for job, _ in diverged)
        raise RunsDiverged(f"{study_name}: {len(diverged)} run(s) stopped on a non-finite loss "
                           f"({runs}; {diverged[0][1]}) and are left out of its table; the "
                           f"same command retries them (from their last checkpoint, if any; "
                           f"a seeded divergence comes back)")
    return meta


def _table_jobs(study_name: str, options: BenchOptions, jobs: list[dict]) -> list[dict]:
    """The jobs the study's files are written from: `jobs`, and under `--rows` the finished
    runs of every row at the profile's seeds or `--seeds`, the more (and the started ones, which
    the table names as unfinished), so that an invocation that fills in some rows redraws the
    whole table, in the study's order (seed by seed, then the
    baselines). A run trained with another config than its row now declares (a pick changed
    since) is left out, as a row that cannot be planned now (no pick yet) is, each said."""
    if options.rows is None:
        return jobs
    study = get_study(study_name)
    seeds = max(options.seeds or 0, study.budget(options.profile).seeds)
    every = {job["run_dir"]: job for job in jobs}
    for spec in study.rows(options.profile):
        try:
            planned = plan_jobs(study_name, options.profile, seeds, options.out, (spec.label,))
        except ValueError as error:
            print(f"marl-arm bench: row {spec.label!r} is left out of the table: {error}",
                  file=sys.stderr)
            continue
        # a started run that has not finished (one that diverged, say) is named in the table
        for job in (j for j in planned if is_finished(j) or os.path.isdir(j["run_dir"])):
            if job["run_dir"] in every:
                continue
            if config_differences(job):
                print(f"marl-arm bench: {job['run_dir']} is left out of the table: it was "
                      f"trained with another config than row {job['label']!r} now has",
                      file=sys.stderr)
                continue
            every[job["run_dir"]] = job
    order = {spec.label: index for index, spec in enumerate(study.rows(options.profile))}
    return sorted(every.values(), key=lambda job: (job["kind"] == "baseline", job["seed"],
                                                   order.get(job["label"], 0)))


def _was_derived(job: dict) -> bool:
    """Whether a finished job's result was taken from another study's run (`bench.reuse`)."""
    from marl_arm.bench.jobs import finished_result
    from marl_arm.bench.reuse import DERIVED_FROM

    return DERIVED_FROM in (finished_result(job) or {})


def _refuse_another_profiles_folder(study_dir: str, profile: str) -> None:
    """A `ValueError` when `study_dir` holds the table of another profile: a study's folder
    keeps one profile's table, runs file, meta and exports (its runs live apart, in
    `runs/<profile>/`), so this invocation would replace them and their history."""
    meta_path = os.path.join(study_dir, META_NAME)
    if not os.path.exists(meta_path):
        return
    held = read_meta(meta_path).get("profile")
    if held not in (None, profile):
        raise ValueError(f"{study_dir} holds the study's {held!r} table; the {profile!r} "
                         f"profile's would replace it: pass another --out")


def _say_kept(jobs: list[dict], rerun_stale: bool) -> None:
    """One line on stderr for each kind of run left to a checkout ahead of this one (of a commit
    this one does not descend from): unfinished runs of newer code, not resumed here
    (`jobs.started_ahead`), and, under `--rerun-stale`, stale results it keeps
    (`jobs.is_retirable`)."""
    kinds = [("leaves", "unfinished run(s) started", started_ahead)]
    if rerun_stale:
        kinds.append(("--rerun-stale keeps", "stale run(s) trained", stale_and_ahead))
    for verb, what, commit_of in kinds:
        kept = [(job, commit) for job in jobs if (commit := commit_of(job))]
        if kept:
            print(f"marl-arm bench: {verb} {len(kept)} {what} at a commit this checkout does "
                  f"not descend from (e.g. {kept[0][1][:12]}, "
                  f"{os.path.basename(kept[0][0]['run_dir'])}): newer work than this "
                  f"checkout's; judge them from that commit or a later one", file=sys.stderr)


def _refuse_changed_configs(jobs: list[dict], rerun_stale: bool = False) -> None:
    """A `ValueError` when a job's directory was trained with another config than the study
    now declares: its result (or checkpoint) would be reused under the wrong row. Under
    `rerun_stale` a finished stale run this checkout may retire (`jobs.is_retirable`) is not
    refused: it is retrained as the row now has it (a row whose configuration came from a sweep
    that has since been rerun). A stale run of a checkout ahead of this one is refused too."""
    for job in jobs:
        if rerun_stale and is_retirable(job):
            continue
        differences = config_differences(job)
        if differences:
            raise ValueError(f"{job['run_dir']} was trained with another config than row "
                             f"{job['label']!r} now has ({'; '.join(differences[:3])}): move "
                             f"it away, or use another --out")


def _write_study_files(study_name: str, options: BenchOptions, jobs: list[dict],
                       study_dir: str, command: str, origin: dict, counts: dict) -> dict:
    write_runs(study_dir, jobs)  # runs.jsonl changes only with its table
    partial = os.path.join(study_dir, PARTIAL_RUNS_NAME)
    if os.path.exists(partial):
        os.remove(partial)
    return write_report(study_name, options.profile, jobs, study_dir, command, origin,
                        {"workers": options.workers, "ray_address": options.ray_address,
                         **counts})


def _execute(jobs: list[dict], options: BenchOptions, waited_for: list[dict]):
    """Run `jobs`; yields (job, None) as each job finishes, or (job, the `TrainingDiverged`)
    for one whose loss became non-finite. A job another invocation holds is left to it and
    waited for after the rest (and appended to `waited_for`), so that two invocations on one
    folder share the work and each job is trained once."""
    for job, outcome in _execute_pass(jobs, options, wait=False):
        if isinstance(outcome, DirectoryBusy):
            tqdm.write(f"marl-arm bench: {outcome}; waiting for it", file=sys.stderr)
            waited_for.append(job)
        else:
            yield job, outcome
    yield from _execute_pass(list(waited_for), options, wait=True)


def _execute_pass(jobs: list[dict], options: BenchOptions, wait: bool):
    """Yields (job, None) as each job finishes, (job, TrainingDiverged) for one that
    diverged, or (job, DirectoryBusy) for a job that another process holds when `wait` is
    false."""
    if not jobs:
        return
    if options.ray_address:
        yield from _execute_ray(jobs, options, wait)
    elif options.workers == 1:
        for job in jobs:
            yield job, _outcome(functools.partial(run_job, job, wait=wait))
    else:
        yield from _execute_processes(jobs, options.workers, wait)


def _outcome(get_result) -> DirectoryBusy | TrainingDiverged | None:
    """Call `get_result`; the `DirectoryBusy` or `TrainingDiverged` (a diverged run) it
    raised, if it did."""
    try:
        get_result()
    except (DirectoryBusy, TrainingDiverged) as error:
        return getattr(error, "cause", error)  # a Ray task's error carries the original
    return None


def _execute_processes(jobs: list[dict], workers: int, wait_for_holder: bool):
    import multiprocessing

    context = multiprocessing.get_context("spawn")
    # A process of its own for every job: a run's outcome must not depend on which jobs its
    # worker ran before (decisions.md, "a NaN loss that a fresh process does not
    # reproduce"), and a pixel run's replay buffer (gigabytes) goes back to the machine with it.
    with ProcessPoolExecutor(max_workers=workers, mp_context=context, max_tasks_per_child=1,
                             initializer=_exit_with_parent, initargs=(os.getpid(),)) as pool:
        futures = {pool.submit(run_job, job, wait_for_holder): job
                   for job in jobs}
        try:
            while futures:
                done, _ = wait(futures, return_when=FIRST_COMPLETED)
                for future in done:
                    try:
                        outcome = _outcome(future.result)
                    except BrokenProcessPool as error:  # every job of the pool fails with it
                        raise WorkerDied("a worker process ended abruptly (killed, or out of "
                                         "memory); every finished run is kept: run the same "
                                         "command again to resume the others") from error
                    yield futures.pop(future), outcome
        except BaseException:  # an error, or Ctrl-C: no queued job may start after it
            _stop(pool, futures)
            raise


def _stop(pool: ProcessPoolExecutor, futures) -> None:
    """Cancel `pool`'s queued jobs and end its running ones (each resumes from its last
    checkpoint at the next invocation). Leaving the pool's `with` would instead wait for
    every job, queued ones included, before the error or the interrupt got through."""
    for future in futures:
        future.cancel()
    terminate = getattr(pool, "terminate_workers", None)  # Python 3.14+
    if terminate is not None:
        terminate()
        return
    for process in list((pool._processes or {}).values()):  # no public way before 3.14
        process.terminate()


def _exit_with_parent(parent: int) -> None:
    """In a worker process: be sent SIGTERM when the invocation that started it dies (Linux).

    Otherwise a killed `marl-arm bench` leaves its workers training on, orphaned, holding their
    jobs' claims and the machine's cores; killed with it, a worker's run resumes from its last
    checkpoint at the next invocation, as any killed run does.
    """
    if not sys.platform.startswith("linux"):
        return
    import ctypes
    import signal

    pr_set_pdeathsig = 1
    ctypes.CDLL(None, use_errno=True).prctl(pr_set_pdeathsig, signal.SIGTERM)
    if os.getppid() != parent:  # `parent` died before the call took effect
        os.kill(os.getpid(), signal.SIGTERM)


def _execute_ray(jobs: list[dict], options: BenchOptions, wait_for_holder: bool):
    try:
        import ray
    except ImportError as error:
        raise ValueError("--ray-address needs Ray: pip install 'marl-arm[ray]'") from error
    started_here = not ray.is_initialized()
    if started_here:
        address = None if options.ray_address == "local" else options.ray_address
        ray.init(address=address, include_dashboard=False, log_to_driver=False)
    remote = ray.remote(num_cpus=1)(run_job)
    pending = {remote.remote(job, wait_for_holder): job for job in jobs}
    try:
        while pending:
            done, _ = ray.wait(list(pending), num_returns=1)
            outcome = _outcome(functools.partial(ray.get, done[0]))
            yield pending.pop(done[0]), outcome
    finally:
        if started_here:
            ray.shutdown()
