"""The benchmark harness: every study's smoke profile end to end, kill and resume, Ray, statistics,
bad options, and the committed tables recomputed from their committed `runs.jsonl`."""
from __future__ import annotations

import csv
import json
import os
import shutil
import subprocess

import numpy as np
import pytest

from conftest import kill_cli_when, poison_checkpoint, write_picks
from marl_arm.bench import STUDIES, BenchOptions, plan_jobs, run_study
from marl_arm.bench.records import read_runs, to_marl_eval
from marl_arm.bench.stats import (
    iqm,
    iqm_interval,
    mean_band,
    performance_profile,
    probability_of_improvement,
)
from marl_arm.bench.studies import get_study
from marl_arm.bench.study import BASELINE_BLIND_FIELDS, Budget, RunSpec, Study
from marl_arm.bench.tables import ROW, build_table, table_csv
from marl_arm.cli import main as cli_main
from marl_arm.envs.config import ArmGraspConfig
from marl_arm.evaluation import wilson_interval
from marl_arm.provenance import code_hash

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
# Columns that time something: they differ between any two runs, and are not compared.
TIMING_WORDS = ("min", "ms/step", "s per task", "training")
TIMING_FIELDS = ("wall_s", "seconds_per_task", "policy_ms_per_step")


def _bench(study: str, out, **options) -> dict:
    return run_study(study, BenchOptions(study=study, profile="smoke", out=str(out), **options),
                     f"test {study}")


@pytest.fixture(scope="module")
def smoke(tmp_path_factory):
    """Every study's smoke profile, run once in this process."""
    out = tmp_path_factory.mktemp("results")
    for study in STUDIES:
        _bench(study, out)
    return out


def _comparable_rows(study_dir) -> list[dict]:
    return [{k: v for k, v in row.items() if k not in TIMING_FIELDS}
            for row in read_runs(study_dir)]


def _comparable_cells(study_dir) -> list[list[str]]:
    with open(os.path.join(study_dir, "table.csv")) as stream:
        rows = list(csv.reader(stream))
    keep = [k for k, name in enumerate(rows[0]) if not any(w in name for w in TIMING_WORDS)]
    return [[row[k] for k in keep] for row in rows]


@pytest.mark.parametrize("study", sorted(STUDIES))
def test_the_smoke_profile_writes_a_well_formed_table_and_plots(smoke, study):
    study_dir = smoke / study
    jobs = plan_jobs(study, "smoke", None, str(smoke))
    rows = read_runs(study_dir)
    trained = [j for j in jobs if j["kind"] == "train"]
    assert sum(r["kind"] == "final" for r in rows) == len(trained)
    assert sum(r["kind"] == "baseline" for r in rows) == len(jobs) - len(trained)
    for row in rows:  # each rate is its episodes' mean, over the budget's episodes
        assert row["success_rate"] == pytest.approx(np.mean(row["episode_successes"]))
        assert row["episodes"] == len(row["episode_successes"]) == len(row["episode_steps"])
    budget = STUDIES[study].budget("smoke")
    assert {r["episodes"] for r in rows if r["kind"] == "final"} == {budget.final_episodes}
    assert {r["episodes"] for r in rows if r["kind"] == "baseline"} == {budget.baseline_episodes}
    cells = list(csv.reader(open(study_dir / "table.csv")))
    labels = {j["label"] for j in jobs}
    assert {row[0] for row in cells[1:]} == labels
    assert all(len(row) == len(cells[0]) for row in cells)
    markdown = (study_dir / "table.md").read_text()
    assert markdown.count("\n| ") == len(cells)  # the header row and one line per table row
    for plot, _ in STUDIES[study].plots:  # the default plots and the study's own
        assert (study_dir / "plots" / plot).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    meta = json.loads((study_dir / "meta.json").read_text())
    assert meta["profile"] == "smoke" and meta["seeds"] == [0]
    assert meta["versions"]["torchrl"] and meta["machine"]["usable_cores"] >= 1
    exported = json.loads((study_dir / "marl_eval.json").read_text())
    assert set(exported["marl_arm"][study]) == {j["label"] for j in trained}
    assert all(r["code_hash"] == code_hash(r.get("algo")) for r in rows if r["kind"] != "eval")
    for name, _ in STUDIES[study].exports:  # the sweep's picks.json
        assert json.loads((study_dir / name).read_text())
    assert "**Stale**" not in markdown


def test_a_killed_study_resumes_without_losing_a_finished_run(smoke, tmp_path):
    """SIGKILL the study after its first finished run; run it again; same tables, and the
    finished run was not run twice."""
    study = "joints"
    jobs = plan_jobs(study, "smoke", None, str(tmp_path))
    first = os.path.join(jobs[0]["run_dir"], "result.json")
    kill_cli_when(["bench", study, "--profile", "smoke", "--out", str(tmp_path)], first)
    finished_at = os.stat(first).st_mtime_ns
    unfinished = [j for j in jobs if not os.path.exists(os.path.join(j["run_dir"],
                                                                     "result.json"))]
    assert unfinished, "the kill came after the whole study"
    _bench(study, tmp_path)
    assert os.stat(first).st_mtime_ns == finished_at
    assert _comparable_rows(tmp_path / study) == _comparable_rows(smoke / study)
    assert _comparable_cells(tmp_path / study) == _comparable_cells(smoke / study)


def test_ray_tasks_give_the_tables_of_a_local_run(smoke, tmp_path):
    """One learned row and the baselines as Ray tasks: their rows and cells are the local
    run's (the other rows' work would test nothing more, at a minute or two of Ray tasks)."""
    ray = pytest.importorskip("ray")
    row = "replay, 1 process"
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        _bench("replay", tmp_path, ray_address="local", rows=(row,))
    finally:
        ray.shutdown()
    learned = {j["label"] for j in plan_jobs("replay", "smoke", None, str(smoke))
               if j["kind"] == "train"}
    local_rows = [r for r in _comparable_rows(smoke / "replay")
                  if r["label"] == row or r["label"] not in learned]
    assert _comparable_rows(tmp_path / "replay") == local_rows
    local_cells = [c for c in _comparable_cells(smoke / "replay") if c[0] not in learned - {row}]
    assert _comparable_cells(tmp_path / "replay") == local_cells


def test_a_redeclared_study_starts_its_history_anew(smoke, tmp_path):
    """Invocations of the study under another budget, or with a row's config changed, trained
    runs that are not in its table: they are not kept, and their commit is not its own."""
    for change in ("budget", "row"):
        shutil.copytree(smoke / "replay", tmp_path / change / "replay")
        meta_path = tmp_path / change / "replay" / "meta.json"
        meta = json.loads(meta_path.read_text())
        if change == "budget":
            meta["budget"]["train"]["frames"] = 10 * meta["budget"]["train"]["frames"]
        else:
            meta["rows"]["no replay"]["lr"] = 0.5
        meta["invocations"][0]["git_commit"] = "0" * 40
        meta_path.write_text(json.dumps(meta))
        again = _bench("replay", tmp_path / change)
        assert [i["command"] for i in again["invocations"]] == ["test replay"], change
        assert again["git_commit"] != "0" * 40


def test_a_study_whose_runs_were_all_retrained_starts_its_history_anew(smoke, tmp_path):
    """The same declaration, but none of its runs left (they never landed): the invocation
    that retrains them all is the study's whole history, its commit and machine."""
    shutil.copytree(smoke / "replay", tmp_path / "replay")
    shutil.rmtree(tmp_path / "replay" / "runs")
    meta_path = tmp_path / "replay" / "meta.json"
    meta = json.loads(meta_path.read_text())
    meta["invocations"][0]["git_commit"] = "0" * 40
    meta_path.write_text(json.dumps(meta))
    again = _bench("replay", tmp_path)
    assert [i["command"] for i in again["invocations"]] == ["test replay"]
    assert again["git_commit"] != "0" * 40


def test_a_study_re_invoked_keeps_the_invocations_before_it(smoke, tmp_path):
    shutil.copytree(smoke / "replay", tmp_path / "replay")
    meta_path = tmp_path / "replay" / "meta.json"
    meta = json.loads(meta_path.read_text())
    legacy = {**{k: v for k, v in meta.items() if k != "invocations"},
              "command": "an earlier command", "git_commit": "0" * 40}
    meta_path.write_text(json.dumps(legacy))  # the layout written before the history was kept
    again = _bench("replay", tmp_path)
    assert [i["command"] for i in again["invocations"]] == ["an earlier command", "test replay"]
    assert again["invocations"][1]["execution"]["jobs_run_this_invocation"] == 0
    assert again["git_commit"] == "0" * 40  # the commit of the invocation that trained


@pytest.mark.parametrize("argv,match", [
    (["bench", "depthh"], "study must be one of"),
    (["bench", "depth", "--profile", "huge"], "profile must be one of"),
    (["bench", "depth", "--profile", "demo"], "study 'depth' has no 'demo' profile"),
    (["bench", "depth", "--seeds", "0"], "seeds must be"),
    (["bench", "depth", "--workers", "0"], "workers must be"),
    (["plot", "replays"], "study must be one of"),
    (["bench", "depth", "--plan", "--status"], "argument --status: not allowed with argument "
                                               "--plan"),
])
def test_bad_bench_options_are_refused_before_any_work(tmp_path, capsys, argv, match):
    with pytest.raises(SystemExit) as stop:
        cli_main(argv + ["--out", str(tmp_path / "results")])
    assert stop.value.code == 2
    assert match in capsys.readouterr().err
    assert not (tmp_path / "results").exists()


def test_iqm_cuts_the_lowest_and_highest_quarter():
    assert iqm([0, 1, 2, 3, 100, 4, 5, 6]) == pytest.approx(np.mean([2, 3, 4, 5]))
    assert iqm([0.5, np.nan]) == 0.5 and np.isnan(iqm([]))


def test_the_iqm_interval_is_rliables_seeded_bootstrap_and_leaves_numpys_rng_alone():
    scores = [0.59, 0.6, 0.7, 0.5, 0.65]
    np.random.seed(123)
    before = np.random.get_state()[1].copy()
    assert iqm_interval(scores) == pytest.approx((0.61333, 0.53, 0.66667), abs=1e-4)
    assert np.array_equal(np.random.get_state()[1], before)
    assert iqm_interval(scores) == iqm_interval(scores)  # seeded: the same in any process
    assert iqm_interval([0.3]) == (0.3, 0.3, 0.3)
    assert all(np.isnan(iqm_interval([np.nan])))


def test_probability_of_improvement_counts_the_pairs_won():
    # x beats y in 2 + 3 + 4 + 4 of the 16 pairs
    p, low, high = probability_of_improvement([0.5, 0.6, 0.7, 0.8], [0.55, 0.65, 0.1, 0.2])
    assert p == pytest.approx(13 / 16) and low < p <= high
    assert probability_of_improvement([1, 2, 3], [0, 0, 0]) == (1.0, 1.0, 1.0)
    assert probability_of_improvement([0.4, 0.4], [0.4, 0.4])[0] == 0.5
    with pytest.raises(ValueError, match="finite scores on both sides"):
        probability_of_improvement([np.nan], [0.5])


def test_performance_profile_is_the_share_of_runs_above_each_threshold():
    profiles = performance_profile({"a": [0.1, 0.5, 0.9], "b": [0.2, 0.2]}, [0.0, 0.3, 0.6])
    assert profiles["a"][0] == pytest.approx([1, 2 / 3, 1 / 3])
    assert profiles["b"][0].tolist() == [1, 0, 0]


def test_the_learning_curve_band_is_a_bootstrap_of_the_mean():
    mean, low, high = mean_band(np.array([[0.0, 1.0], [1.0, 1.0]]))
    assert mean.tolist() == [0.5, 1.0] and low.tolist() == [0, 1] and high.tolist() == [1, 1]


@pytest.mark.parametrize("successes,trials,expected", [
    (0, 4, (0.0, 0.4899)), (4, 4, (0.5101, 1.0)), (3, 10, (0.1078, 0.6032)),
    (50, 100, (0.4038, 0.5962))])
def test_the_wilson_interval_has_its_known_values(successes, trials, expected):
    assert wilson_interval(successes, trials) == pytest.approx(expected, abs=1e-4)


def test_the_wilson_interval_of_no_trials_is_missing():
    assert all(np.isnan(wilson_interval(0, 0)))


@pytest.mark.parametrize("study,profile", [(name, profile) for name in sorted(STUDIES)
                                           for profile in STUDIES[name].budgets])
def test_baselines_run_on_the_env_config_of_the_learned_rows(study, profile, tmp_path):
    from marl_arm.trainers import ALGORITHMS, TrainConfig

    # every algorithm picked, so that the plan does not hang on how far the committed sweep is
    write_picks(tmp_path, {algo: {"lr": 1e-3} for algo in ALGORITHMS})
    jobs = plan_jobs(study, profile, 1, str(tmp_path))
    baseline_envs = [ArmGraspConfig(**j["env"]) for j in jobs if j["kind"] == "baseline"]
    for job in (j for j in jobs if j["kind"] == "train"):
        trained = TrainConfig.from_options(**job["train"]).env
        blind = {name: getattr(ArmGraspConfig(), name) for name in BASELINE_BLIND_FIELDS}
        assert trained.replace(**blind) in baseline_envs, job["label"]


def test_the_joints_study_trains_six_and_seven_joints_twice_the_state_budget(tmp_path):
    """Under quick, m = 6 and 7 (both learners) train 60,000 frames, every other m the state
    budget's 30,000; the frames column and the table's header say which."""
    from marl_arm.bench.report import _frames_text
    from marl_arm.bench.studies._shared import STATE_QUICK_FRAMES

    write_picks(tmp_path, {"dqn": {"lr": 1e-3}, "vdn": {"lr": 1e-3}})
    trained = [j for j in plan_jobs("joints", "quick", 1, str(tmp_path)) if j["kind"] == "train"]
    frames = {j["label"]: j["train"]["frames"] for j in trained}
    long = {f"{algo} m={m}" for algo in ("dqn", "vdn") for m in (6, 7)}
    assert {label for label, n in frames.items() if n == 2 * STATE_QUICK_FRAMES} == long
    assert {n for label, n in frames.items() if label not in long} == {STATE_QUICK_FRAMES}
    assert all(j["columns"]["frames"] == j["train"]["frames"] for j in trained)
    meta = {"budget": {"train": {"frames": STATE_QUICK_FRAMES}},
            "rows": {j["label"]: j["train"] for j in trained}}
    assert _frames_text(meta) == ("30000 frames per run, 60000 for dqn m=6, vdn m=6, dqn m=7, "
                                  "vdn m=7")


def test_the_pixel_studies_give_the_q_learners_minibatches_of_64_and_ppo_its_own(tmp_path):
    """Under quick every pixel run of a Q-learner learns from minibatches of `Q_PIXEL_BATCH`
    (the CNN update's cost), the PPO family's keep the default, and the state runs theirs."""
    from marl_arm.bench.studies.pixel_recipe import Q_PIXEL_BATCH
    from marl_arm.trainers import ALGORITHMS
    from marl_arm.trainers.algorithms.q_learning import QLearning
    from marl_arm.trainers.config import TrainConfig

    write_picks(tmp_path, {"vdn": {"lr": 1e-3}})
    default = TrainConfig().batch_size
    batches = {}
    for study in ("pixel-recipe", "pixels", "headline"):
        for job in plan_jobs(study, "quick", 1, str(tmp_path)):
            if job["kind"] == "train":
                train = job["train"]
                kind = ("state" if train.get("obs_type", "state") == "state" else
                        "q" if issubclass(ALGORITHMS[train["algo"]], QLearning) else "ppo")
                batches.setdefault(kind, set()).add(train.get("batch_size", default))
    assert batches == {"q": {Q_PIXEL_BATCH}, "ppo": {default}, "state": {default}}
    assert Q_PIXEL_BATCH != default


def test_a_study_whose_rows_differ_on_an_undeclared_env_field_is_refused():
    rows = [RunSpec(f"delta {d}", {}, dict(algo="dqn", delta=d)) for d in (0.02, 0.03)]
    budget = Budget(seeds=1, final_episodes=1, baseline_episodes=1, train={})
    study = Study("s", "t", {"smoke": budget}, lambda profile: rows, (ROW,))
    with pytest.raises(ValueError, match=r"rows differ on env fields \['delta'\]"):
        study.baseline_envs("smoke")
    declared = Study("s", "t", {"smoke": budget}, lambda profile: rows, (ROW,),
                     baseline_columns={"delta": "delta"})
    assert [columns for columns, _ in declared.baseline_envs("smoke")] == [{"delta": 0.02},
                                                                           {"delta": 0.03}]


def test_json_files_hold_null_where_a_number_is_missing(tmp_path):
    from marl_arm.atomic import write_json_atomic

    path = write_json_atomic(tmp_path / "summary.json",
                             {"steps": float("nan"), "rates": [float("inf"), 0.5]})
    assert json.loads(path.read_text(), parse_constant=pytest.fail) == {
        "steps": None, "rates": [None, 0.5]}


def test_runs_convert_to_the_marl_eval_layout():
    row = {"study": "s", "label": "vdn", "seed": 3, "frames": 100, "episode_successes": [1, 0],
           "episode_steps": [9, 50]}
    layout = to_marl_eval([{**row, "kind": "eval"}, {**row, "kind": "eval", "frames": 200},
                           {**row, "kind": "final"}, {**row, "kind": "baseline"}])
    run = layout["marl_arm"]["s"]["vdn"]["seed_3"]
    assert run["step_0"] == {"step_count": 100, "success": [1, 0], "steps": [9, 50]}
    assert run["step_1"]["step_count"] == 200 and run["absolute_metrics"]["success"] == [1, 0]


COMMITTED = [s for s in sorted(STUDIES)
             if os.path.exists(os.path.join(REPO, "results", s, "table.csv"))]


@pytest.mark.parametrize("study", COMMITTED)
def test_a_committed_table_is_recomputed_from_its_runs(study):
    study_dir = os.path.join(REPO, "results", study)
    with open(os.path.join(study_dir, "table.csv")) as stream:
        committed = stream.read()
    assert table_csv(build_table(get_study(study), read_runs(study_dir))) == committed


def test_steps_per_success_says_how_many_seeds_it_is_over_when_some_never_succeeded():
    from marl_arm.bench.tables import group_rows, learned

    def final(seed, steps):
        return {"kind": "final", "label": "dqn", "columns": {}, "seed": seed,
                "success_rate": 0.5, "mean_success_steps": steps}
    cell = learned("mean_success_steps")
    some = group_rows([final(0, 10.0), final(1, None), final(2, 20.0)])[0]
    every = group_rows([final(0, 10.0), final(1, 20.0)])[0]
    none = group_rows([final(0, None), final(1, None)])[0]
    assert (cell(some), cell(every), cell(none)) == ("15.0 (2/3)", "15.0", "–")


def test_the_converging_note_says_how_many_episodes_a_training_evaluation_had():
    from marl_arm.bench.tables import common_note, group_rows

    def row(kind, frames, episodes):
        return {"kind": kind, "label": "dqn", "columns": {}, "seed": 0, "frames": frames,
                "success_rate": 0.9, "episodes": episodes}
    groups = group_rows([row("eval", 1000, 20), row("eval", 2000, 20), row("final", 2000, 100)])
    assert "first evaluation during training (of 20 episodes," in common_note("held-out", groups)
    assert "training with success" in common_note("held-out", group_rows([row("final", 1, 9)]))


@pytest.mark.parametrize("seeds, says", [(3, "at 3 seeds the plain mean"),
                                         (5, "at 5 seeds the mean of the middle 3"),
                                         (8, "at 8 seeds the mean of the middle 4")])
def test_the_success_note_says_what_the_iqm_averages_at_the_rows_number_of_seeds(seeds, says):
    from marl_arm.bench.stats import iqm
    from marl_arm.bench.tables import common_note, group_rows

    finals = [{"kind": "final", "label": "dqn", "columns": {}, "seed": seed,
               "success_rate": float(seed)} for seed in range(seeds)]
    assert f"held-out episodes ({says})" in common_note("held-out", group_rows(finals))
    kept = int(says.split()[-1]) if "middle" in says else seeds  # and it is what iqm averages
    cut = (seeds - kept) // 2
    assert iqm(np.arange(seeds, dtype=float)) == pytest.approx(
        np.mean(np.arange(seeds)[cut:seeds - cut]))


@pytest.mark.parametrize("steps", [float("nan"), None])
def test_eval_prints_a_dash_when_nothing_succeeded(steps):
    from marl_arm.cli import _format_eval

    result = {"success_rate": 0.0, "success_ci95_low": 0.0, "success_ci95_high": 0.49,
              "episodes": 4, "first_seed": 1_000_000, "mean_success_steps": steps,
              "seconds_per_task": 0.1, "policy_ms_per_step": 0.2}
    assert "; - steps per success;" in _format_eval(result)


def test_a_study_is_stale_unless_trained_with_the_current_code():
    from marl_arm.bench.freshness import stale_reason

    current = code_hash()
    assert stale_reason({"code_hash": current, "git_commit": "abc"}) is None
    assert "before code hashes were recorded" in stale_reason({"git_commit": "abc"})
    assert "trained with code 000000000000" in stale_reason({"code_hash": "0" * 64,
                                                             "git_commit": "abc"})


def _new_git_repo(path):
    """`git(*args)` (its output, stripped) in a new repository at `path`."""
    def git(*args):
        return subprocess.run(["git", *args], cwd=path, check=True, capture_output=True,
                              text=True).stdout.strip()

    git("init", "-q")
    git("config", "user.email", "test@example.com")
    git("config", "user.name", "test")
    return git


def test_a_study_trained_at_another_commits_training_code_or_a_dirty_one_is_stale(tmp_path):
    """The commits of the invocations are checked against the checkout with git: one whose
    training code differs makes the study stale; one whose other files differ does not, nor one
    git does not know or one with uncommitted changes (the runs' hashes judge those)."""
    from marl_arm.bench.freshness import stale_reason, training_code_changes

    git = _new_git_repo(tmp_path)
    (tmp_path / "marl_arm" / "sim").mkdir(parents=True)
    (tmp_path / "marl_arm" / "sim" / "grasp.py").write_text("SUBSTEPS = 16\n")
    (tmp_path / "README.md").write_text("one\n")
    git("add", "-A")
    git("commit", "-qm", "first")
    first = git("rev-parse", "HEAD")
    (tmp_path / "README.md").write_text("two\n")
    git("commit", "-qam", "docs only")
    docs_only = git("rev-parse", "HEAD")
    (tmp_path / "marl_arm" / "sim" / "grasp.py").write_text("SUBSTEPS = 8\n")
    git("commit", "-qam", "the grasp")

    def reason(*commits):
        meta = {"code_hash": "any", "invocations": [{"git_commit": c} for c in commits]}
        return stale_reason(meta, [], current="any", root=str(tmp_path))

    assert training_code_changes(first, str(tmp_path)) == ["marl_arm/sim/grasp.py"]
    assert training_code_changes("0" * 40, str(tmp_path)) is None
    assert reason(git("rev-parse", "HEAD")) is None
    assert reason("0" * 40) is None  # a commit this clone lacks cannot be judged
    assert "differs from this checkout's in marl_arm/sim/grasp.py" in reason(docs_only)
    assert reason(first + "-dirty") is None


def test_an_invocation_none_of_whose_runs_stands_is_superseded(tmp_path):
    """Retrained piecemeal, a study's earlier invocations at other training code drop out of
    its header and of the commit rule once no run of the table carries their code's hash;
    one that trained a standing run stays, and so does one git cannot judge."""
    from marl_arm.bench.freshness import split_superseded
    from marl_arm.bench.report import _commits
    from marl_arm.provenance import code_hash_at

    git = _new_git_repo(tmp_path)
    (tmp_path / "marl_arm" / "sim").mkdir(parents=True)
    (tmp_path / "marl_arm" / "sim" / "grasp.py").write_text("SUBSTEPS = 16\n")
    git("add", "-A")
    git("commit", "-qm", "first")
    first = git("rev-parse", "HEAD")
    (tmp_path / "marl_arm" / "sim" / "grasp.py").write_text("SUBSTEPS = 8\n")
    git("commit", "-qam", "the grasp")
    second = git("rev-parse", "HEAD")
    hashes = {c: code_hash_at(c, None, str(tmp_path)) for c in (first, second)}
    assert None not in hashes.values() and hashes[first] != hashes[second]
    assert code_hash_at("0" * 40, None, str(tmp_path)) is None
    invocations = [{"git_commit": c} for c in (first, second, first + "-dirty", "0" * 40, None)]

    standing, superseded = split_superseded(invocations, [(None, hashes[second])] * 2,
                                            str(tmp_path))
    assert superseded == invocations[:1] and standing == invocations[1:]
    standing, superseded = split_superseded(invocations, [(None, hashes[first]),
                                                          (None, hashes[second])],
                                            str(tmp_path))
    assert superseded == [] and standing == invocations
    meta = {"invocations": [{"git_commit": second}], "superseded_invocations": [{}, {}]}
    assert _commits(meta) == (f"commit `{second}` (and 2 earlier invocations whose runs have "
                              f"all been retrained since, in `meta.json`)")


def test_code_hash_at_a_commit_is_the_hash_of_its_checkout():
    from marl_arm.bench.freshness import training_code_changes
    from marl_arm.provenance import code_hash_at, git_commit

    commit = (git_commit() or "").removesuffix("-dirty")
    if not commit or training_code_changes(commit) != []:
        pytest.skip("needs a git checkout whose training code is its commit's")
    for algo in (None, "dqn", "mappo"):
        assert code_hash_at(commit, algo) == code_hash(algo)


def test_a_commit_that_changed_another_algorithms_module_leaves_a_study_current(tmp_path):
    """Between the commit a study ran at and the checkout, only the PPO family's module
    changed: a table of dqn rows (and one of baselines) is current by the commit rule, one with
    a ppo run that commit trained is stale and names the file, and so is one whose rows are not
    known; a ppo run retrained since (another hash) leaves that commit's PPO module out of it."""
    from marl_arm.bench.freshness import _commit_reason, passed_over_changes
    from marl_arm.provenance import code_hash_at

    git = _new_git_repo(tmp_path)
    algorithms = tmp_path / "marl_arm" / "trainers" / "algorithms"
    algorithms.mkdir(parents=True)
    for module in ("base", "dqn", "q_learning", "clipped_ppo", "ppo", "__init__"):
        (algorithms / f"{module}.py").write_text("x = 1\n")
    git("add", "-A")
    git("commit", "-qm", "first")
    first = git("rev-parse", "HEAD")
    (algorithms / "clipped_ppo.py").write_text("x = 2\n")
    (algorithms / "__init__.py").write_text("x = 2\n")  # the registry: no run executes it
    git("commit", "-qam", "the PPO family")
    meta = {"invocations": [{"git_commit": first}]}

    def run(algo, at=first):
        return {"label": algo, "kind": "final", "algo": algo,
                "code_hash": code_hash_at(at, algo, str(tmp_path)) if at else "0" * 64}

    def reason(*runs, rows=True):
        baseline = {"label": "random", "kind": "baseline", "algo": None, "code_hash": "any"}
        return _commit_reason(meta, str(tmp_path), [*runs, baseline] if rows else None)

    assert reason(run("dqn")) is None
    assert reason() is None
    assert passed_over_changes(meta, [run("dqn")], str(tmp_path)) == [
        (first, ["marl_arm/trainers/algorithms/__init__.py",
                 "marl_arm/trainers/algorithms/clipped_ppo.py"])]  # for its table to name
    assert passed_over_changes(meta, [run("ppo")], str(tmp_path)) == []
    assert reason(run("dqn"), run("ppo")).endswith(
        "differs from this checkout's in marl_arm/trainers/algorithms/clipped_ppo.py; rerun it "
        "to make it current")
    assert reason(run("dqn"), run("ppo", at=None)) is None  # ppo retrained at another commit
    assert "clipped_ppo.py" in reason(rows=False)
    assert "clipped_ppo.py" in reason(run("dqn"), {**run("dqn"), "algo": "no-such-algo"})
    (algorithms / "base.py").write_text("x = 2\n")  # every algorithm's base
    git("commit", "-qam", "the base")
    assert "base.py" in reason(run("dqn"))


def test_each_run_says_whether_it_was_trained_with_the_current_code():
    from marl_arm.bench.freshness import stale_reason

    old = "0" * 64
    meta = {"code_hash": old, "git_commit": "abc"}  # the runs' own hashes outrank the meta's

    def row(label, kind, trained_with, algo="dqn"):
        return {"label": label, "kind": kind, "code_hash": trained_with, "algo": algo}

    fresh = [row("dqn", "final", code_hash("dqn")), row("dqn", "eval", None),
             row("vdn", "final", code_hash("vdn"), "vdn"),
             row("random", "baseline", code_hash(), None)]
    assert stale_reason(meta, fresh) is None
    swapped = row("vdn", "final", code_hash("dqn"), "vdn")  # another algorithm's code
    reason = stale_reason(meta, fresh + [swapped, row("ppo", "final", None, "ppo")])
    assert reason.startswith("rows vdn, ppo were trained with code ")
    assert "unrecorded" in reason
    # a long list is cut short and counted; labels holding commas are told apart
    sweep = [row(f"dqn lr={rate}", "final", old) for rate in range(12)]
    assert stale_reason(meta, sweep).startswith(
        "all 12 rows (dqn lr=0, dqn lr=1, dqn lr=2, dqn lr=3, dqn lr=4, dqn lr=5, dqn lr=6, "
        "dqn lr=7 and 4 more) were trained with code 000000000000")
    headline = [row("vdn, state, cube", "final", old), row("dqn, image, cube", "final", old)]
    assert stale_reason(meta, headline).startswith(
        "rows `vdn, state, cube`, `dqn, image, cube` were trained with code 000000000000")
    # a later invocation's meta carries today's hash; its runs, trained before, carry none
    current_meta = {"code_hash": code_hash(), "git_commit": "abc"}
    assert "recorded no code hash" in stale_reason(current_meta, [row("dqn", "final", None)])
    assert stale_reason(current_meta, []) is None
    gone = row("gone", "final", "1" * 64, "no-such-algo")  # no longer registered: stale
    assert stale_reason(meta, fresh + [gone]).startswith("row gone was trained")


def test_the_code_hash_follows_the_training_code_only(tmp_path, monkeypatch):
    import marl_arm.provenance as provenance

    package = tmp_path / "repo" / "marl_arm"
    algorithms = package / "trainers" / "algorithms"
    for folder in (package / "bench", algorithms):
        folder.mkdir(parents=True)
    modules = ("base", "q_learning", "dqn", "vdn", "qmix", "__init__")
    for path in (package / "bench" / "code.py", package / "cli.py",
                 package / "trainers" / "code.py", *(algorithms / f"{m}.py" for m in modules)):
        path.write_text("x = 1\n")
    monkeypatch.setattr(provenance, "REPO_ROOT", str(tmp_path / "repo"))
    first = {algo: provenance.code_hash(algo) for algo in (None, "dqn", "qmix")}

    def after(path, algos_changed):
        path.write_text(path.read_text() + "x = 2\n")
        now = {algo: provenance.code_hash(algo) for algo in first}
        assert {algo for algo in first if now[algo] != first[algo]} == algos_changed
        first.update(now)

    after(package / "bench" / "code.py", set())         # how tables are drawn
    after(package / "cli.py", set())
    after(algorithms / "__init__.py", set())            # the registry
    after(algorithms / "qmix.py", {"qmix"})             # one algorithm's own module
    after(algorithms / "q_learning.py", {"dqn", "qmix"})  # their family's
    after(package / "trainers" / "code.py", {None, "dqn", "qmix"})  # every run's


def test_plot_says_a_study_trained_without_a_code_hash_is_stale(tmp_path, capsys):
    """Neither its runs nor its meta.json recorded the code they were trained with (the
    layout written before hashes were): the study is stale, and says at which commit."""
    study_dir = tmp_path / "replay"
    study_dir.mkdir()
    with open(os.path.join(REPO, "results", "replay", "runs.jsonl")) as stream:
        rows = [{k: v for k, v in json.loads(line).items() if k != "code_hash"}
                for line in stream]
    (study_dir / "runs.jsonl").write_text("".join(json.dumps(row) + "\n" for row in rows))
    with open(os.path.join(REPO, "results", "replay", "meta.json")) as stream:
        meta = {k: v for k, v in json.load(stream).items() if k != "code_hash"}
    (study_dir / "meta.json").write_text(json.dumps(meta))
    cli_main(["plot", "replay", "--out", str(tmp_path)])
    assert "(stale: trained at commit" in capsys.readouterr().out
    assert "**Stale** (as of this table's last redraw): trained at commit" in \
        (study_dir / "table.md").read_text()


def test_a_table_resumed_across_commits_names_them_and_says_whether_it_is_current(
        tmp_path, monkeypatch):
    """The headline was trained by three invocations at three commits: its header names all
    three, and says "Current" only while every run's hash is its algorithm's current one (and,
    here taken as given, the commits' training code is the checkout's)."""
    import marl_arm.bench.freshness as freshness
    from marl_arm.bench.report import regenerate

    monkeypatch.setattr(freshness, "training_code_changes", lambda commit, root=None: [])

    study_dir = tmp_path / "headline"
    study_dir.mkdir()
    # The committed headline's meta, its history made three invocations at three commits (the
    # committed history grows as the headline is retrained; this test must not follow it).
    meta = json.loads(open(os.path.join(REPO, "results", "headline", "meta.json")).read())
    commits = [digit * 40 for digit in "abc"]
    meta["invocations"] = [{**meta["invocations"][0], "git_commit": commit}
                           for commit in commits]
    meta.pop("superseded_invocations", None)
    (study_dir / "meta.json").write_text(json.dumps(meta))
    rows = [json.loads(line) for line in
            open(os.path.join(REPO, "results", "headline", "runs.jsonl"))]

    def redraw(hash_of):
        with open(study_dir / "runs.jsonl", "w") as stream:
            for row in rows:
                stream.write(json.dumps({**row, "code_hash": hash_of(row)}) + "\n")
        regenerate(str(study_dir))
        return (study_dir / "table.md").read_text().split("\n| ")[0]

    current = redraw(lambda row: code_hash(row.get("algo") if row["kind"] == "final" else None))
    assert "3 invocations at commits " + ", ".join(f"`{c}`" for c in commits) in current
    assert "**Current**" in current and "**Stale**" not in current
    stale = redraw(lambda row: "0" * 64 if row.get("algo") == "vdn" else
                   code_hash(row.get("algo") if row["kind"] == "final" else None))
    assert "**Stale**" in stale and "**Current**" not in stale
    assert "rows `vdn, state, cube`, `vdn, state, training objects` were trained" in stale


def test_rows_picks_a_subset_of_a_study_by_label(tmp_path):
    jobs = plan_jobs("action-space", "quick", 2, str(tmp_path), rows=("dqn", "vdn"))
    assert sorted({j["label"] for j in jobs if j["kind"] == "train"}) == ["dqn", "vdn"]
    assert sum(j["kind"] == "train" for j in jobs) == 4
    with pytest.raises(ValueError, match=r"rows must be labels of action-space's rows .*'dqn'.*"
                                         r"got \['dqn', 'DQN'\]"):
        BenchOptions(study="action-space", rows=("dqn", "DQN"))
    with pytest.raises(ValueError, match="not of 'all'"):
        BenchOptions(study="all", rows=("dqn",))


def test_an_invocation_of_some_rows_redraws_the_whole_table(smoke, tmp_path):
    """`--rows` fills in rows; the table it writes keeps every row the study has finished."""
    shutil.copytree(smoke / "joints", tmp_path / "joints")
    first = get_study("joints").rows("smoke")[0].label
    _bench("joints", tmp_path, rows=(first,))
    assert _comparable_cells(tmp_path / "joints") == _comparable_cells(smoke / "joints")
    assert _comparable_rows(tmp_path / "joints") == _comparable_rows(smoke / "joints")
    meta = json.loads((tmp_path / "joints" / "meta.json").read_text())
    assert set(meta["rows"]) == {spec.label for spec in get_study("joints").rows("smoke")}
    assert len(meta["invocations"]) == 2  # the same declaration: its history goes on


def test_a_diverged_run_is_left_out_of_a_table_that_names_it(smoke, tmp_path, capsys):
    """One run of a study diverges (resumed from a checkpoint whose weights are NaN, as a
    diverged update leaves them): the other runs' results stand, the table is written without
    it and names it with its error, and the command fails with one line that says so."""
    from marl_arm.atomic import write_json_atomic
    from marl_arm.trainers import TrainConfig, Trainer

    study = "replay"
    shutil.copytree(smoke / study, tmp_path / study)
    jobs = plan_jobs(study, "smoke", None, str(tmp_path))
    job = next(j for j in jobs if j["kind"] == "train")
    shutil.rmtree(job["run_dir"])
    config = TrainConfig.from_options(**job["train"], out=job["run_dir"])
    Trainer(config.replace(frames=config.frames // 2)).run()  # a checkpoint halfway
    poison_checkpoint(config.out)
    write_json_atomic(os.path.join(config.out, "config.json"), config.to_dict())
    others = {j["run_dir"]: os.stat(os.path.join(j["run_dir"], "result.json")).st_mtime_ns
              for j in jobs if j is not job}

    capsys.readouterr()
    with pytest.raises(SystemExit) as exit_info:
        cli_main(["bench", study, "--profile", "smoke", "--out", str(tmp_path)])
    assert exit_info.value.code == 2
    error = capsys.readouterr().err.strip().splitlines()[-1]
    assert error.startswith(f"marl-arm bench: error: {study}: 1 run(s) stopped on a "
                            f"non-finite loss ({job['label']!r} seed 0; ")
    assert f"the loss became nan at frame {config.frames}" in error
    assert not os.path.exists(os.path.join(job["run_dir"], "result.json"))
    assert {d: os.stat(os.path.join(d, "result.json")).st_mtime_ns for d in others} == others
    assert job["label"] not in {row["label"] for row in read_runs(tmp_path / study)}
    named = (f"**Not in this table**: {job['label']} seed 0 (the loss became nan at frame "
             f"{config.frames}")
    assert named in (tmp_path / study / "table.md").read_text()
    other = next(j["label"] for j in jobs if j["kind"] == "train" and j["label"] != job["label"])
    _bench(study, tmp_path, rows=(other,))  # redrawing from another row still names the run
    assert named in (tmp_path / study / "table.md").read_text()


def test_rerun_stale_retrains_a_run_of_other_code_from_scratch_and_a_kill_keeps_its_result(
        smoke, tmp_path):
    """One finished run records another code hash, in its result and as the hash its directory
    started with (as after a training-code change). A plain bench keeps it and calls the table
    stale; `--rerun-stale`, killed once the old run is retired, has kept the old result aside;
    run again, the run is trained from scratch (not resumed: its result would say "mixed") to
    the seeded result of today's code, the table is current, and no other run was touched."""
    from marl_arm.atomic import write_json_atomic
    from marl_arm.bench.jobs import STALE_RESULT_NAME, process_commit, read_result

    study = "replay"
    shutil.copytree(smoke / study, tmp_path / study)
    jobs = plan_jobs(study, "smoke", None, str(tmp_path))
    job = next(j for j in jobs if j["kind"] == "train")
    old = {**read_result(job), "code_hash": "0" * 64}
    write_json_atomic(os.path.join(job["run_dir"], "result.json"), old)
    with open(os.path.join(job["run_dir"], "code_hash.txt"), "w") as stream:
        stream.write("0" * 64 + "\n")
    others = {j["run_dir"]: os.stat(os.path.join(j["run_dir"], "result.json")).st_mtime_ns
              for j in jobs if j is not job}

    _bench(study, tmp_path)
    assert read_result(job) == old
    assert f"row `{job['label']}` was trained with code 000000000000" in \
        (tmp_path / study / "table.md").read_text()
    argv = ["bench", study, "--profile", "smoke", "--out", str(tmp_path), "--rerun-stale"]
    kill_cli_when(argv, os.path.join(job["run_dir"], STALE_RESULT_NAME))
    assert not os.path.exists(os.path.join(job["run_dir"], "result.json"))
    with open(os.path.join(job["run_dir"], STALE_RESULT_NAME)) as stream:
        assert json.load(stream) == old
    cli_main(argv)
    assert read_result(job)["code_hash"] == code_hash(job["train"]["algo"])
    assert read_result(job)["commit"] == process_commit()
    assert not os.path.exists(os.path.join(job["run_dir"], STALE_RESULT_NAME))
    assert {d: os.stat(os.path.join(d, "result.json")).st_mtime_ns for d in others} == others
    assert _comparable_rows(tmp_path / study) == _comparable_rows(smoke / study)
    assert "**Current**" in (tmp_path / study / "table.md").read_text()


def test_rerun_stale_keeps_a_stale_run_trained_at_a_commit_this_checkout_does_not_descend_from(
        smoke, tmp_path, capsys):
    """Two checkouts share a results folder and a later one retrained a run with its newer
    code: from this checkout the run is stale (other code), but it was trained at a commit this
    checkout does not descend from, so `--rerun-stale` keeps it and says so, and `--status`
    says why; the table calls it stale all the same."""
    from marl_arm.atomic import write_json_atomic
    from marl_arm.bench.jobs import read_result
    from marl_arm.bench.status import run_status

    study = "replay"
    shutil.copytree(smoke / study, tmp_path / study)
    job = next(j for j in plan_jobs(study, "smoke", None, str(tmp_path)) if j["kind"] == "train")
    ahead = {**read_result(job), "code_hash": "0" * 64, "commit": "f" * 40}
    write_json_atomic(os.path.join(job["run_dir"], "result.json"), ahead)
    with open(os.path.join(job["run_dir"], "code_hash.txt"), "w") as stream:
        stream.write("0" * 64 + "\n" + "f" * 40 + "\n")  # its (kept) checkpoint's, as trained
    capsys.readouterr()
    _bench(study, tmp_path, rerun_stale=True)
    assert read_result(job) == ahead
    err = capsys.readouterr().err
    assert "--rerun-stale keeps 1 stale run(s)" in err and "unfinished" not in err
    assert run_status(job) == ("stale", "trained with code 000000000000 at commit ffffffffffff, "
                               "which this checkout does not descend from; --rerun-stale keeps it")
    assert "**Stale**" in (tmp_path / study / "table.md").read_text()


def test_an_unfinished_run_of_newer_code_started_ahead_of_this_checkout_is_left_to_it(
        smoke, tmp_path, capsys):
    """A run interrupted in a checkout ahead of this one (its checkpoint's hash file names
    other code and a commit this checkout does not descend from): this checkout does not
    resume it with its older code (the result would be "mixed"), says so on one line, and
    `--status` says whose it is; its checkpoint is kept."""
    from marl_arm.bench.jobs import needs_running
    from marl_arm.bench.status import run_status
    from marl_arm.trainers.checkpoint import has_checkpoint

    study = "replay"
    shutil.copytree(smoke / study, tmp_path / study)
    job = next(j for j in plan_jobs(study, "smoke", None, str(tmp_path)) if j["kind"] == "train"
               and has_checkpoint(j["run_dir"]))
    os.remove(os.path.join(job["run_dir"], "result.json"))
    with open(os.path.join(job["run_dir"], "code_hash.txt"), "w") as stream:
        stream.write("0" * 64 + "\n" + "f" * 40 + "\n")
    capsys.readouterr()
    _bench(study, tmp_path, rerun_stale=True)
    assert not os.path.exists(os.path.join(job["run_dir"], "result.json"))
    assert has_checkpoint(job["run_dir"])
    assert "marl-arm bench: leaves 1 unfinished run(s) started at a commit" in \
        capsys.readouterr().err
    state, detail = run_status(job)
    assert state == "interrupted" and detail.endswith(
        "started at commit ffffffffffff with other code, which this checkout does not descend "
        "from: left to that checkout")
    with open(os.path.join(job["run_dir"], "code_hash.txt"), "w"):
        pass  # an empty hash file (a kill as it was written): other code, of no commit
    assert needs_running(job) and run_status(job)[0] == "interrupted"


def test_a_commit_is_ahead_of_a_checkout_unless_the_checkout_descends_from_it(tmp_path):
    """On a repository of a commit, its child and a branch off the first: from the first, the
    child and the branch are ahead; from the child, the first is not (dirty or not), the branch
    and a commit the repository lacks are; an unrecorded commit never is."""
    from marl_arm.bench.jobs import _descends_from, trained_ahead

    git = _new_git_repo(tmp_path)
    (tmp_path / "a.txt").write_text("a")
    git("add", "-A")
    git("commit", "-qm", "first")
    first = git("rev-parse", "HEAD")
    git("checkout", "-qb", "side")
    (tmp_path / "a.txt").write_text("side")
    git("commit", "-qam", "side")
    side = git("rev-parse", "HEAD")
    git("checkout", "-q", first)
    (tmp_path / "a.txt").write_text("child")
    git("commit", "-qam", "child")
    child = git("rev-parse", "HEAD")
    git("checkout", "-q", first)
    root = str(tmp_path)
    _descends_from.cache_clear()  # its answers hold for a process whose checkout stays put
    assert trained_ahead(child, root) and trained_ahead(side, root)
    assert not trained_ahead(first, root)
    git("checkout", "-q", child)
    _descends_from.cache_clear()
    assert not trained_ahead(first, root) and not trained_ahead(first + "-dirty", root)
    assert trained_ahead(side, root) and trained_ahead("f" * 40, root)
    assert not trained_ahead(None, root)
    _descends_from.cache_clear()


def test_rerun_stale_retrains_a_run_another_invocation_finished_with_other_code_meanwhile(
        smoke, tmp_path, monkeypatch):
    """A run unfinished when `--rerun-stale` planned is finished meanwhile by another
    invocation running other code (this one waited for its claim): once this one holds it, it
    is retrained with today's code, not taken as finished."""
    import marl_arm.bench.runner as runner
    from marl_arm.atomic import write_json_atomic
    from marl_arm.bench.jobs import read_result

    study = "replay"
    shutil.copytree(smoke / study, tmp_path / study)
    job = next(j for j in plan_jobs(study, "smoke", None, str(tmp_path)) if j["kind"] == "train")
    finished_elsewhere = {**read_result(job), "code_hash": "0" * 64}
    shutil.rmtree(job["run_dir"])  # unfinished when this invocation plans
    execute = runner._execute

    def finished_by_another_invocation(pending, *args):
        write_json_atomic(os.path.join(job["run_dir"], "result.json"), finished_elsewhere)
        return execute(pending, *args)

    monkeypatch.setattr(runner, "_execute", finished_by_another_invocation)
    _bench(study, tmp_path, rerun_stale=True)
    assert read_result(job)["code_hash"] == code_hash(job["train"]["algo"])
    assert "**Current**" in (tmp_path / study / "table.md").read_text()


def test_rerun_stale_retrains_a_stale_run_of_another_config_and_refuses_a_current_one(
        smoke, tmp_path):
    """A row whose configuration changed (the sweep it reads its picks from was rerun) over
    a finished run of other code: `--rerun-stale` retrains it as the row now has it. A run of
    today's code with another config is still refused: its result would be lost."""
    from marl_arm.atomic import write_json_atomic
    from marl_arm.bench.jobs import config_differences, read_result

    study = "replay"
    shutil.copytree(smoke / study, tmp_path / study)
    jobs = [j for j in plan_jobs(study, "smoke", None, str(tmp_path)) if j["kind"] == "train"]
    stale, current = jobs[0], jobs[1]
    for job in (stale, current):  # as committed: the result alone, which holds the config
        for name in set(os.listdir(job["run_dir"])) - {"result.json"}:
            path = os.path.join(job["run_dir"], name)
            if os.path.isdir(path):
                shutil.rmtree(path)
            else:
                os.remove(path)
    result_of_current = read_result(current)
    result = read_result(stale)
    changed = {**result, "config": {**result["config"], "lr": 0.5}}
    write_json_atomic(os.path.join(stale["run_dir"], "result.json"),
                      {**changed, "code_hash": "0" * 64})
    assert config_differences(stale) == [f"lr: 0.5 there, {result['config']['lr']!r} here"]
    argv = ["bench", study, "--profile", "smoke", "--out", str(tmp_path)]
    with pytest.raises(SystemExit):
        cli_main(argv)
    cli_main([*argv, "--rerun-stale"])
    assert config_differences(stale) == []
    assert read_result(current) == result_of_current
    assert read_result(stale)["code_hash"] == code_hash(stale["train"]["algo"])

    write_json_atomic(os.path.join(current["run_dir"], "result.json"),
                      {**result_of_current,
                       "config": {**result_of_current["config"], "lr": 0.5}})
    with pytest.raises(SystemExit):
        cli_main([*argv, "--rerun-stale"])
    assert read_result(current)["config"]["lr"] == 0.5


def test_the_headline_evaluates_every_run_on_each_object_set(smoke):
    from marl_arm.bench.studies.headline import EVALUATIONS

    finals = [r for r in read_runs(smoke / "headline") if r["kind"] == "final"]
    budget = STUDIES["headline"].budget("smoke")
    assert finals and all(set(r["evaluations"]) == {name for name, _ in EVALUATIONS}
                          for r in finals)
    for row in finals:
        assert all(e["episodes"] == budget.final_episodes for e in row["evaluations"].values())
        trained_on = "cube" if row["columns"]["trained_on"] == "cube" else "training objects"
        same = row["evaluations"][trained_on]  # its own objects: the final evaluation itself
        assert same["episode_successes"] == row["episode_successes"]
    table = (smoke / "headline" / "table.md").read_text()
    assert "Against the paper's 92.37%" in table and "success, test objects" in table


def test_plot_all_redraws_the_studies_that_ran_and_names_the_others(tmp_path, capsys):
    study_dir = tmp_path / "replay"
    study_dir.mkdir()
    for name in ("runs.jsonl", "meta.json"):
        shutil.copy(os.path.join(REPO, "results", "replay", name), study_dir)
    cli_main(["plot", "all", "--out", str(tmp_path)])
    out = capsys.readouterr().out
    assert f"replay: {study_dir / 'table.md'}, plots/" in out
    assert f"headline: not run yet (no {tmp_path / 'headline' / 'meta.json'})" in out
    assert (study_dir / "table.md").exists() and not (tmp_path / "headline").exists()


def test_a_commit_is_dirty_by_its_code_not_by_the_tables_a_study_rewrites(tmp_path):
    from marl_arm.provenance import git_commit

    def git(*args):
        subprocess.run(["git", *args], cwd=tmp_path, check=True, capture_output=True)

    (tmp_path / "results").mkdir()
    (tmp_path / "results" / "table.md").write_text("old table\n")
    (tmp_path / "code.py").write_text("x = 1\n")
    git("init", "-q")
    git("add", ".")
    git("-c", "user.name=t", "-c", "user.email=t@t", "commit", "-qm", "first")
    clean = git_commit(str(tmp_path))
    assert len(clean) == 40
    (tmp_path / "results" / "table.md").write_text("a study in flight rewrote it\n")
    assert git_commit(str(tmp_path)) == clean
    (tmp_path / "code.py").write_text("x = 2\n")
    assert git_commit(str(tmp_path)) == clean + "-dirty"


def test_a_profile_does_not_write_over_another_profiles_table(smoke, tmp_path):
    """The committed tables are the quick profile's; `marl-arm bench sweep --profile smoke`
    into the same folder would replace its table, meta (with its history) and picks."""
    shutil.copytree(smoke / "replay", tmp_path / "replay")
    meta = tmp_path / "replay" / "meta.json"
    meta.write_text(json.dumps({**json.loads(meta.read_text()), "profile": "quick"}))
    before = (tmp_path / "replay" / "table.md").read_text()
    with pytest.raises(ValueError, match=r"replay holds the study's 'quick' table; the 'smoke' "
                                         r"profile's would replace it: pass another --out"):
        _bench("replay", tmp_path)
    assert (tmp_path / "replay" / "table.md").read_text() == before


def test_rerun_stale_starts_afresh_an_unfinished_run_that_began_with_other_code(smoke, tmp_path):
    """A run interrupted under other training code (its checkpoint and the hash it started
    with are another code's): a plain bench resumes it and its result says "mixed"; with
    `--rerun-stale` it is trained from scratch to today's seeded result."""
    from marl_arm.bench.jobs import read_result
    from marl_arm.trainers.checkpoint import has_checkpoint

    study = "replay"
    for rerun_stale in (False, True):
        out = tmp_path / str(rerun_stale)
        shutil.copytree(smoke / study, out / study)
        job = next(j for j in plan_jobs(study, "smoke", None, str(out)) if j["kind"] == "train"
                   and has_checkpoint(j["run_dir"]))  # trained, not taken from another study
        os.remove(os.path.join(job["run_dir"], "result.json"))  # its checkpoint stays
        with open(os.path.join(job["run_dir"], "code_hash.txt"), "w") as stream:
            stream.write("0" * 64 + "\n")
        _bench(study, out, rerun_stale=rerun_stale)
        trained_with = read_result(job)["code_hash"]
        if rerun_stale:
            assert trained_with == code_hash(job["train"]["algo"])
            assert _comparable_rows(out / study) == _comparable_rows(smoke / study)
        else:
            assert trained_with.startswith("mixed:000000000000+")
