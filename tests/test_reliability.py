"""Files read from disk run nothing; corrupt checkpoints, full disks, diverged losses and two
processes on one directory end in one-line errors, never in lost results (issue 14)."""

from __future__ import annotations

import errno
import json
import os
import re
import shutil
import subprocess
import sys
import time

import pytest
import torch

from conftest import poison_checkpoint
from marl_arm.bench import BenchOptions, plan_jobs, run_study
from marl_arm.cli import main as cli_main
from marl_arm.locks import LOCK_NAME, DirectoryBusy, claim, holder_of, is_held
from marl_arm.trainers import TrainConfig, Trainer
from marl_arm.trainers.checkpoint import (
    CHECKPOINT_NAME,
    FORMAT,
    PREVIOUS_NAME,
    CheckpointError,
    buffer_state,
    from_plain,
    load_buffer_state,
    load_checkpoint,
    save_checkpoint,
    to_plain,
)
from marl_arm.trainers.metrics import read_metrics
from marl_arm.trainers.trainer import TrainingDiverged

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
TINY = dict(algo="dqn", frames=300, frames_per_batch=100, eval_every=100, eval_episodes=2,
            batch_size=32, updates_per_batch=2, max_cycles=15, object_set="cube",
            buffer_size=1000)


def tiny(out, **changes) -> TrainConfig:
    return TrainConfig.from_options(**{**TINY, **changes, "out": str(out)})


def cli_argv(config: TrainConfig) -> list[str]:
    """`marl-arm train` options that give `config`."""
    argv = []
    for name, value in config.to_options().items():
        flag = name.replace("_", "-")
        argv.append(f"--{'' if value else 'no-'}{flag}" if isinstance(value, bool)
                    else f"--{flag}={value}")
    return argv


def one_line_error(capsys, argv: list[str]) -> str:
    """Run `marl-arm *argv`, which must fail with status 2; its error line (the only one
    beside the progress bars, no traceback)."""
    capsys.readouterr()  # what came before is not the command's
    with pytest.raises(SystemExit) as stop:
        cli_main(argv)
    assert stop.value.code == 2
    lines = [line for line in re.split(r"[\r\n]", capsys.readouterr().err)
             if line.strip() and not re.match(r".* seed \d+: +\d+%\|", line)]
    assert len(lines) == 1 and lines[0].startswith(f"marl-arm {argv[0]}: error: "), lines
    return lines[0]


def history(out) -> list[tuple]:
    return [(r["kind"], r["frames"], r.get("loss"), r.get("success_rate"))
            for r in read_metrics(out)]


def assert_same_run(one, other) -> None:
    """Same metrics (but for timings) and the same final weights."""
    assert history(one) == history(other)
    weights = [load_checkpoint(out)["modules"] for out in (one, other)]
    for module, state in weights[1].items():
        for name, value in state.items():  # tensors, and a target updater's counter
            same = (torch.equal(weights[0][module][name], value) if torch.is_tensor(value)
                    else weights[0][module][name] == value)
            assert same, (module, name)


@pytest.fixture(scope="module")
def straight(tmp_path_factory):
    """A tiny uninterrupted 300-frame run, with checkpoints at 100, 200 and 300 frames."""
    config = tiny(tmp_path_factory.mktemp("straight") / "run")
    Trainer(config).run()
    return config


class ShellCommand:
    """Unpickling this runs `command` in a shell: what a crafted checkpoint would hold."""

    def __init__(self, command: str):
        self.command = command

    def __reduce__(self):
        return os.system, (self.command,)


# -- checkpoints that run nothing ------------------------------------------------------------
def test_a_crafted_checkpoint_runs_nothing(tmp_path, capsys):
    marker = tmp_path / "the-payload-ran"
    run_dir = tmp_path / "shared-run"
    run_dir.mkdir()
    torch.save({"format": FORMAT, "modules": ShellCommand(f"touch {marker}")},
               run_dir / CHECKPOINT_NAME)
    line = one_line_error(capsys, ["eval", str(run_dir), "--episodes", "1"])
    assert str(run_dir / CHECKPOINT_NAME) in line and "posix.system" in line
    with pytest.raises(CheckpointError, match="refused"):
        Trainer(tiny(run_dir), resume=True)
    assert not marker.exists()


def test_a_checkpoint_is_saved_as_plain_containers_only(straight, tmp_path):
    payload = load_checkpoint(straight.out)
    torch.save(payload["rng"], tmp_path / "rng.pt")  # numpy's state holds an ndarray
    with pytest.raises(Exception, match="numpy"):
        torch.load(tmp_path / "rng.pt", weights_only=True)
    torch.load(os.path.join(straight.out, CHECKPOINT_NAME), weights_only=True)
    with pytest.raises(TypeError, match=r"payload\['agent'\].*ShellCommand"):
        save_checkpoint(tmp_path, {"agent": ShellCommand("true")})
    assert not (tmp_path / CHECKPOINT_NAME).exists()


# -- corrupt checkpoints -----------------------------------------------------------------------
def _truncate(path) -> None:
    data = open(path, "rb").read()
    open(path, "wb").write(data[: len(data) // 2])


def _garbage(path) -> None:
    open(path, "wb").write(b"not a checkpoint\n" * 64)


@pytest.mark.parametrize("damage", [_truncate, _garbage], ids=["truncated", "garbage"])
def test_an_unreadable_checkpoint_is_one_line_and_resume_falls_back(straight, tmp_path, capsys,
                                                                    damage):
    """eval refuses in one line; resume starts from the older checkpoint, saying so, and still
    ends where the uninterrupted run did."""
    part = straight.replace(frames=200, out=str(tmp_path / "part"))
    Trainer(part).run()
    newest = os.path.join(part.out, CHECKPOINT_NAME)
    damage(newest)
    line = one_line_error(capsys, ["eval", part.out, "--episodes", "1"])
    assert line.startswith(f"marl-arm eval: error: {newest}: unreadable checkpoint (")
    assert PREVIOUS_NAME in line  # and it points at the older one
    Trainer(straight.replace(out=part.out), resume=True).run()
    warning = capsys.readouterr().err
    assert f"{newest}: unreadable checkpoint" in warning and "resuming from the older" in warning
    assert_same_run(part.out, straight.out)


@pytest.mark.parametrize("changes", [dict(prioritized=True), dict(memmap=True)])
def test_prioritized_and_memmap_buffers_resume_exactly(tmp_path, changes):
    whole = tiny(tmp_path / "whole", **changes)
    Trainer(whole).run()
    part = whole.replace(frames=100, out=str(tmp_path / "part"))
    Trainer(part).run()
    Trainer(whole.replace(out=part.out), resume=True).run()
    assert_same_run(part.out, whole.out)


@pytest.mark.parametrize("changes", [{}, dict(memmap=True)], ids=["memory", "memmap"])
def test_a_checkpoint_holds_the_filled_rows_of_the_buffer_only(tmp_path, changes):
    """Not the whole capacity (1000 rows here) when 200 frames were collected."""
    config = tiny(tmp_path / "run", frames=200, eval_every=200, **changes)
    Trainer(config).run()
    storage = load_checkpoint(config.out)["buffer"]["_storage"]
    assert storage["_len"] == 200
    observations = storage["_storage"]["observation"]
    assert observations.shape[0] == 200


def test_buffer_state_writes_the_filled_rows_and_loads_them_back(tmp_path):
    """Saved, 100 rows of a 10,000-row storage take about 100 rows' bytes (a slice saved as
    it is would carry its whole storage), and load back where they were."""
    from tensordict import TensorDict
    from torchrl.data import LazyTensorStorage, TensorDictReplayBuffer

    def buffer():
        return TensorDictReplayBuffer(storage=LazyTensorStorage(10_000), batch_size=8)

    full = buffer()
    full.extend(TensorDict({"pixels": torch.randint(0, 255, (100, 16, 16, 3), dtype=torch.uint8),
                            "reward": torch.randn(100, 1)}, [100]))
    path = tmp_path / "buffer.pt"
    torch.save(to_plain(buffer_state(full)), path)
    row_bytes = 16 * 16 * 3 + 4 + 8  # pixels, reward, index
    assert os.path.getsize(path) < 2 * 100 * row_bytes + 20_000
    restored = buffer()
    load_buffer_state(restored, from_plain(torch.load(path, weights_only=True)))
    assert len(restored) == 100
    assert torch.equal(restored[:100]["pixels"], full[:100]["pixels"])
    restored.extend(full[:5])  # and it goes on filling after them
    assert len(restored) == 105


def test_a_prefetching_buffer_checkpoints_and_resumes(tmp_path):
    """Its queue of prefetched samples (TensorDicts) goes through the plain format too. Not
    compared with an uninterrupted run: the prefetch thread draws from torch's RNG while the
    checkpoint is taken, so which draws the checkpoint holds depends on the thread's timing."""
    part = tiny(tmp_path / "part", frames=100, prefetch=2)
    Trainer(part).run()
    assert load_checkpoint(part.out)["buffer"]["_prefetch_state"]["queue"]
    Trainer(part.replace(frames=200), resume=True).run()
    assert [r["frames"] for r in read_metrics(part.out) if r["kind"] == "train"] == [100, 200]


# -- a full disk -------------------------------------------------------------------------------
def _full_disk_save(payload, stream) -> None:
    """torch.save on a disk that fills up halfway."""
    stream.write(b"PK\x03\x04 half a checkpoint")
    raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))


def test_a_full_disk_during_a_checkpoint_keeps_the_previous_ones(straight, tmp_path, capsys,
                                                                 monkeypatch):
    part = straight.replace(frames=200, out=str(tmp_path / "part"))
    Trainer(part).run()
    names = (CHECKPOINT_NAME, PREVIOUS_NAME, "final_eval.json")
    before = {name: open(os.path.join(part.out, name), "rb").read() for name in names}
    monkeypatch.setattr(torch, "save", _full_disk_save)
    line = one_line_error(capsys, ["train", *cli_argv(straight.replace(out=part.out)),
                                   "--resume"])
    assert f"no space left on the device while writing {part.out}/{CHECKPOINT_NAME}" in line
    assert {name: open(os.path.join(part.out, name), "rb").read() for name in names} == before
    assert not [name for name in os.listdir(part.out) if name.endswith(".tmp")]


def test_a_full_disk_during_a_table_write_keeps_the_previous_table(tmp_path, capsys,
                                                                    monkeypatch):
    """`marl-arm plot` rewriting a committed study's table on a full disk."""
    study_dir = tmp_path / "joints"
    shutil.copytree(os.path.join(REPO, "results", "joints"), study_dir)
    before = {name: (study_dir / name).read_bytes() for name in ("table.md", "table.csv")}

    def full_disk_fsync(handle):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(os, "fsync", full_disk_fsync)
    line = one_line_error(capsys, ["plot", "joints", "--out", str(tmp_path)])
    assert f"no space left on the device while writing {study_dir / 'table.md'}" in line
    assert {name: (study_dir / name).read_bytes() for name in before} == before
    assert not [name for name in os.listdir(study_dir) if name.endswith(".tmp")]


# -- a diverged loss ---------------------------------------------------------------------------
def test_a_nan_loss_stops_the_run(straight, tmp_path, capsys):
    """Weights gone NaN (as a diverged update leaves them) give a NaN loss at the next update:
    the run stops with an error row in metrics.jsonl and a non-zero exit."""
    part = straight.replace(frames=100, out=str(tmp_path / "part"))
    Trainer(part).run()
    poison_checkpoint(part.out)
    line = one_line_error(capsys, ["train", *cli_argv(straight.replace(out=part.out)),
                                   "--resume"])
    assert "the loss became nan at frame 200" in line
    last = read_metrics(part.out)[-1]
    assert last["kind"] == "error" and "the loss became nan" in last["error"]
    with pytest.raises(TrainingDiverged):
        Trainer(straight.replace(out=part.out), resume=True).run()


def test_a_batch_without_an_update_records_no_loss(tmp_path):
    config = tiny(tmp_path / "run", frames=200, batch_size=150, eval_every=200)
    Trainer(config).run()
    losses = [r["loss"] for r in read_metrics(config.out) if r["kind"] == "train"]
    assert losses[0] is None and isinstance(losses[1], float)


# -- one owner per directory -------------------------------------------------------------------
def _wait_for_holder(lock_path, child, timeout_s=120) -> None:
    deadline = time.monotonic() + timeout_s
    while not (os.path.exists(lock_path) and open(lock_path).read().strip()):
        assert child.poll() is None and time.monotonic() < deadline
        time.sleep(0.05)


def test_two_trainings_on_one_run_directory(tmp_path, capsys):
    """The second is refused naming the first's pid; killed, the first frees the directory."""
    config = tiny(tmp_path / "run", frames=100_000, eval_every=50_000)
    child = subprocess.Popen([sys.executable, "-m", "marl_arm.cli", "train", *cli_argv(config)],
                             stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        _wait_for_holder(os.path.join(config.out, LOCK_NAME), child)
        line = one_line_error(capsys, ["train", *cli_argv(config), "--resume"])
        assert f"{config.out} is in use by pid {child.pid} " in line
        with pytest.raises(DirectoryBusy):
            claim(config.out)
    finally:
        child.kill()
        child.wait()
    claim(config.out).release()  # the kernel dropped the killed holder's lock


def _bench_child(out):
    return subprocess.Popen([sys.executable, "-m", "marl_arm.cli", "bench", "joints",
                             "--profile", "smoke", "--out", str(out)],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)


def test_two_bench_invocations_share_the_work(tmp_path):
    """Two `marl-arm bench` on one folder: each job trained once, by one of them, and the
    table of one invocation; a finished job is never run again, even with its checkpoints
    corrupted."""
    shared, alone = tmp_path / "shared", tmp_path / "alone"
    first = _bench_child(shared)
    time.sleep(1.0)
    second = _bench_child(shared)
    errors = [child.communicate(timeout=900)[1] for child in (first, second)]
    assert [first.returncode, second.returncode] == [0, 0], errors
    assert "is in use by pid" in "".join(errors)  # one said which process held which job
    run_study("joints", BenchOptions(study="joints", profile="smoke", out=str(alone)), "alone")
    jobs = plan_jobs("joints", "smoke", None, str(shared))
    for job in (j for j in jobs if j["kind"] == "train"):
        frames = [r["frames"] for r in read_metrics(job["run_dir"]) if r["kind"] == "train"]
        assert frames == sorted(set(frames)), job["run_dir"]  # no row written twice
        assert load_checkpoint(job["run_dir"])["counters"]["starts"] == 1
    _assert_same_study(shared / "joints", alone / "joints")

    results = {job["run_dir"]: os.stat(os.path.join(job["run_dir"], "result.json")).st_mtime_ns
               for job in jobs}
    trained = next(job for job in jobs if job["kind"] == "train")
    for name in (CHECKPOINT_NAME, PREVIOUS_NAME):
        _garbage(os.path.join(trained["run_dir"], name))
    again = run_study("joints", BenchOptions(study="joints", profile="smoke", out=str(shared)),
                      "again")
    assert again["invocations"][-1]["execution"]["jobs_run_this_invocation"] == 0
    assert {run_dir: os.stat(os.path.join(run_dir, "result.json")).st_mtime_ns
            for run_dir in results} == results

    # what a commit keeps of the study (.gitignore: each run's result.json, no checkpoint or
    # config.json) is a finished study on another machine
    landed = tmp_path / "landed"
    shutil.copytree(shared / "joints", landed / "joints", ignore=lambda folder, names: [
        name for name in names if os.path.isfile(os.path.join(folder, name))
        and os.path.basename(os.path.dirname(os.path.dirname(folder))) == "runs"
        and name != "result.json"])
    there = run_study("joints", BenchOptions(study="joints", profile="smoke", out=str(landed)),
                      "landed")
    assert there["invocations"][-1]["execution"]["jobs_run_this_invocation"] == 0
    from test_bench import _comparable_cells, _comparable_rows

    assert _comparable_rows(landed / "joints") == _comparable_rows(alone / "joints")
    assert _comparable_cells(landed / "joints") == _comparable_cells(alone / "joints")


def _assert_same_study(one, other) -> None:
    from test_bench import _comparable_cells, _comparable_rows

    assert _comparable_rows(one) == _comparable_rows(other)
    assert _comparable_cells(one) == _comparable_cells(other)
    meta = json.loads((one / "meta.json").read_text())
    assert len(meta["invocations"]) == 2  # both invocations recorded, neither lost


def test_a_killed_bench_takes_its_worker_processes_with_it(tmp_path):
    """Killed, `marl-arm bench --workers 2` leaves no worker training on, orphaned, holding
    its job and a core (their runs resume from their checkpoints next time)."""
    bench = subprocess.Popen([sys.executable, "-m", "marl_arm.cli", "bench", "joints",
                              "--profile", "smoke", "--workers", "2", "--out", str(tmp_path)],
                             stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline, workers = time.monotonic() + 300, []
    try:  # killed once both workers train (their imports done, their jobs' configs written)
        while len(workers) < 2 or len(list(tmp_path.glob("*/runs/*/*/config.json"))) < 2:
            assert bench.poll() is None and time.monotonic() < deadline
            time.sleep(0.1)
            workers = [child for child in _children(bench.pid)
                       if "spawn_main" in " ".join(_cmdline(child))]
    finally:
        bench.kill()
        bench.wait()
    deadline = time.monotonic() + 60
    while any(_running(worker) for worker in workers) and time.monotonic() < deadline:
        time.sleep(0.1)
    alive = [worker for worker in workers if _running(worker)]
    for orphan in alive:
        orphan.kill()
    assert not alive


def test_a_killed_worker_process_ends_the_bench_with_one_line(tmp_path):
    """A `--workers` process killed under the bench (as the out-of-memory killer does) ends
    it with one line and status 2, not a traceback; the runs it finished stay."""
    out, log = tmp_path / "results", tmp_path / "stderr.txt"
    with open(log, "w") as stderr:
        bench = subprocess.Popen([sys.executable, "-m", "marl_arm.cli", "bench", "joints",
                                  "--profile", "smoke", "--workers", "2", "--out", str(out)],
                                 stdout=subprocess.DEVNULL, stderr=stderr)
    deadline, training = time.monotonic() + 300, None
    try:  # a worker killed in the middle of its run, once another run has finished
        while training is None or not list(out.glob("*/runs/*/*/result.json")):
            assert bench.poll() is None and time.monotonic() < deadline
            time.sleep(0.05)
            training = _a_worker_training(out, bench.pid)
        finished = {path: path.read_bytes() for path in out.glob("*/runs/*/*/result.json")}
        training.kill()
        bench.wait(timeout=120)
    finally:
        bench.kill()
    err = log.read_text()
    assert bench.returncode == 2 and finished
    (line,) = [line for line in err.splitlines() if line.startswith("marl-arm bench: error")]
    assert line.startswith("marl-arm bench: error: a worker process ended abruptly") and \
        "run the same command again" in line
    assert "Traceback" not in err
    assert all(path.read_bytes() == data for path, data in finished.items())


def _a_worker_training(out, bench_pid: int):
    """A worker process of the bench at `bench_pid` that holds an unfinished run under `out`
    (each job has a process of its own, so a worker that has just finished one is on its way
    out), or None."""
    workers = {child.pid: child for child in _children(bench_pid)
               if "spawn_main" in " ".join(_cmdline(child))}
    for lock in out.glob(f"*/runs/*/*/{LOCK_NAME}"):
        if (lock.parent / "result.json").exists() or not is_held(str(lock)):
            continue
        pid = int(holder_of(str(lock)).split()[1])  # "pid N on HOST (...)"
        if pid in workers:
            return workers[pid]
    return None


def _children(pid: int) -> list:
    import psutil

    try:
        return psutil.Process(pid).children()
    except psutil.Error:
        return []


def _cmdline(process) -> list[str]:
    import psutil

    try:
        return process.cmdline()
    except psutil.Error:  # a child that came and went (git, run by provenance)
        return []


def _running(process) -> bool:
    """Alive and not a zombie (an orphan's zombie waits for a reaper that may never come)."""
    import psutil

    try:
        return process.status() != psutil.STATUS_ZOMBIE
    except psutil.Error:
        return False


def test_a_forked_child_does_not_keep_a_killed_holders_claim(tmp_path):
    """A collector's forked workers inherit the lock file; the claim still dies with its holder."""
    child_pid = tmp_path / "child.pid"
    holder = subprocess.Popen([sys.executable, "-c", (
        "import os, time\n"
        "from marl_arm.locks import claim\n"
        f"owner = claim({str(tmp_path)!r})\n"
        "if os.fork() == 0:\n"
        f"    open({str(child_pid)!r}, 'w').write(str(os.getpid()))\n"
        "    time.sleep(60)\n"
        "    os._exit(0)\n"
        "time.sleep(60)\n")])
    try:
        _wait_for_holder(os.path.join(tmp_path, LOCK_NAME), holder)
        # The holder is killed only once its child exists: killed before it forks, no child
        # would ever write its pid.
        deadline = time.monotonic() + 120
        while not (child_pid.exists() and child_pid.read_text()):
            assert holder.poll() is None and time.monotonic() < deadline
            time.sleep(0.05)
        with pytest.raises(DirectoryBusy, match=f"pid {holder.pid} "):
            claim(tmp_path)
    finally:
        holder.kill()
        holder.wait()
    child = int(child_pid.read_text())
    try:
        os.kill(child, 0)  # the forked child is still alive ...
        claim(tmp_path).release()  # ... and the directory is free
    finally:
        os.kill(child, 9)


def test_a_study_refuses_a_run_directory_trained_with_another_config(tmp_path):
    """Its result would otherwise stand for a row it was not trained as."""
    from marl_arm.bench.jobs import config_differences

    job = next(j for j in plan_jobs("replay", "smoke", 1, str(tmp_path)) if j["kind"] == "train")
    os.makedirs(job["run_dir"])
    config = TrainConfig.from_options(**job["train"], out=job["run_dir"]).to_dict()
    older = {k: v for k, v in config.items() if k != "precision"}  # written before the field
    with open(os.path.join(job["run_dir"], "config.json"), "w") as stream:
        json.dump(older, stream)
    assert config_differences(job) == []
    with open(os.path.join(job["run_dir"], "config.json"), "w") as stream:
        json.dump({**older, "lr": 0.5, "precision": "bfloat16"}, stream)
    assert sorted(config_differences(job)) == ["lr: 0.5 there, 0.0003 here",
                                               "precision: 'bfloat16' there, 'float32' here"]
    with pytest.raises(ValueError, match="was trained with another config than row"):
        run_study("replay", BenchOptions(study="replay", profile="smoke", out=str(tmp_path)),
                  "test")
    # a directory as committed holds its result.json only: the result's config is compared
    os.remove(os.path.join(job["run_dir"], "config.json"))
    with open(os.path.join(job["run_dir"], "result.json"), "w") as stream:
        json.dump({"config": {**config, "lr": 0.5},
                   "final": {"episodes": job["final_episodes"]}}, stream)
    assert config_differences(job) == ["lr: 0.5 there, 0.0003 here"]


@pytest.mark.skipif(not os.path.isdir(os.path.join(REPO, ".git")), reason="not a git checkout")
def test_git_keeps_a_studys_results_and_each_runs_result_only():
    """A study's runs land as their result.json (a study resumes from what was committed); their
    checkpoints, configs and metrics, and the demo's runs/, stay out."""
    kept = ["results/replay/table.md", "results/replay/runs/quick/dqn-seed0/result.json"]
    left = ["results/replay/runs/quick/dqn-seed0/checkpoint.pt",
            "results/replay/runs/quick/dqn-seed0/config.json",
            "results/replay/runs/quick/dqn-seed0/tensorboard/events",
            "runs/demo/action-space/runs/demo/dqn-seed0/result.json"]
    ignored = subprocess.run(["git", "check-ignore", "--no-index", *kept, *left], cwd=REPO,
                             capture_output=True, text=True).stdout.split()
    assert ignored == left


def test_a_run_resumed_under_other_code_records_that_its_code_was_mixed(tmp_path):
    """A run resumed from another code's checkpoint records both hashes; one that left no
    checkpoint starts afresh under this code, whatever hash its first start wrote."""
    from marl_arm.bench.jobs import STARTED_WITH_NAME, run_job
    from marl_arm.provenance import code_hash

    fresh, resumed = [next(j for j in plan_jobs("replay", "smoke", 1, str(tmp_path / name))
                           if j["kind"] == "train") for name in ("fresh", "resumed")]
    for job in fresh, resumed:
        os.makedirs(job["run_dir"])
        with open(os.path.join(job["run_dir"], STARTED_WITH_NAME), "w") as stream:
            stream.write("0" * 64 + "\n")  # as if its first start had run other code
    # the resumed one's checkpoint, as that other code left it
    Trainer(TrainConfig.from_options(**resumed["train"], out=resumed["run_dir"])).run()
    assert run_job(fresh)["code_hash"] == code_hash("dqn")
    assert run_job(resumed)["code_hash"] == f"mixed:{'0' * 12}+{code_hash('dqn')[:12]}"


def test_every_bench_job_runs_in_a_process_of_its_own(tmp_path):
    """`--workers` starts a fresh process for each job: a run's outcome cannot depend on the
    jobs its worker ran before. Each job's lock file names the last process that held it."""
    from marl_arm.bench.runner import _execute_processes

    jobs = [job for job in plan_jobs("joints", "smoke", None, str(tmp_path))
            if job["kind"] == "baseline"][:3]  # more jobs than workers: two would share one
    for job in jobs:
        job["episodes"] = 1
    outcomes = list(_execute_processes(jobs, workers=2, wait_for_holder=True))
    assert [outcome for _, outcome in outcomes] == [None] * len(jobs)
    holders = {open(os.path.join(job["run_dir"], LOCK_NAME)).read().split()[1]
               for job in jobs}
    assert len(holders) == len(jobs)


def test_a_failing_job_stops_the_workers_and_starts_no_queued_job(tmp_path):
    """One job of `--workers 2` fails at once while the other trains: the error comes through
    without waiting for the running job to end (it would then have written its result), and no
    queued job starts after it (leaving the pool's `with` would have run them all first)."""
    from marl_arm.bench.runner import _execute_processes

    jobs = [job for job in plan_jobs("joints", "smoke", None, str(tmp_path))
            if job["kind"] == "baseline"][:5]
    for job in jobs:
        job["episodes"] = 2000  # minutes of episodes each: none ends during the test
    jobs[0]["controller"] = "no such controller"
    with pytest.raises(KeyError, match="no such controller"):
        for _ in _execute_processes(jobs, workers=2, wait_for_holder=True):
            pass
    assert not any(os.path.exists(os.path.join(job["run_dir"], "result.json")) for job in jobs)
    # the running job's worker was ended, and the queued jobs never claimed their directories
    assert [os.path.exists(os.path.join(job["run_dir"], LOCK_NAME)) for job in jobs[2:]] == \
        [False] * 3


def test_a_checkpoint_without_a_modules_state_is_refused_by_name(tmp_path, capsys):
    """A checkpoint of older training code holds no state for the target updater (its copy
    counter): resuming from it could not be exact, and `marl-arm train --resume` says so on one
    line instead of a KeyError."""
    config = tiny(tmp_path / "run", frames=100)
    Trainer(config).run()
    payload = load_checkpoint(config.out)
    del payload["modules"]["target_updater"]
    save_checkpoint(config.out, payload)
    with pytest.raises(CheckpointError, match=r"holds no state for \['target_updater'\]"):
        Trainer(config.replace(frames=200), resume=True)
    line = one_line_error(capsys, ["train", *cli_argv(config.replace(frames=200)), "--resume"])
    assert "start the run afresh" in line


def test_a_half_written_metrics_row_is_dropped_at_resume(tmp_path):
    """A kill (or a full disk) mid-write leaves the last row of `metrics.jsonl` torn: the
    resume drops it with the rows past its checkpoint; a torn row before the end is named."""
    from marl_arm.trainers.metrics import MetricsLog

    log = MetricsLog(str(tmp_path))
    for frames in (100, 200, 300):
        log.write("train", frames, 1.0, {"loss": 0.5})
    log.close()
    with open(log.path, "a") as stream:
        stream.write('{"kind": "train", "fra')
    log.truncate_after(200)
    assert [row["frames"] for row in read_metrics(str(tmp_path))] == [100, 200]
    with open(log.path, "w") as stream:
        stream.write('{"kind": "train", "fra\n{"kind": "train", "frames": 100}\n')
    with pytest.raises(ValueError, match="metrics.jsonl: line 1 is not a metrics row"):
        log.truncate_after(200)
