"""The benchmark harness: every study's smoke profile end to end, kill and resume, Ray, statistics,
bad options, and the committed tables recomputed from their committed `runs.jsonl`."""
from __future__ import annotations

import csv
import json
import os
import shutil

import numpy as np
import pytest

from conftest import kill_cli_when
from marl_arm.bench import STUDIES, BenchOptions, plan_jobs, run_study
from marl_arm.bench.records import read_runs, to_marl_eval
from marl_arm.bench.stats import iqm, mean_band, stratified_bootstrap_ci
from marl_arm.bench.tables import build_table, table_csv
from marl_arm.cli import main as cli_main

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
    assert all(0.0 <= r["success_rate"] <= 1.0 for r in rows)
    cells = list(csv.reader(open(study_dir / "table.csv")))
    labels = {j["label"] for j in jobs}
    assert {row[0] for row in cells[1:]} == labels
    assert all(len(row) == len(cells[0]) for row in cells)
    markdown = (study_dir / "table.md").read_text()
    assert markdown.count("\n| ") == len(cells)  # the header row and one line per table row
    for plot in ("learning_curves.png", "success.png"):
        assert (study_dir / "plots" / plot).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    meta = json.loads((study_dir / "meta.json").read_text())
    assert meta["profile"] == "smoke" and meta["seeds"] == [0]
    assert meta["versions"]["torchrl"] and meta["machine"]["usable_cores"] >= 1
    exported = json.loads((study_dir / "marl_eval.json").read_text())
    assert set(exported["marl_arm"][study]) == {j["label"] for j in trained}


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
    ray = pytest.importorskip("ray")
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        _bench("joints", tmp_path, ray_address="local")
    finally:
        ray.shutdown()
    assert _comparable_rows(tmp_path / "joints") == _comparable_rows(smoke / "joints")
    assert _comparable_cells(tmp_path / "joints") == _comparable_cells(smoke / "joints")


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
    (["bench", "depth", "--seeds", "0"], "seeds must be"),
    (["bench", "depth", "--workers", "0"], "workers must be"),
    (["plot", "replays"], "study must be one of"),
])
def test_bad_bench_options_are_refused_before_any_work(tmp_path, capsys, argv, match):
    with pytest.raises(SystemExit) as stop:
        cli_main(argv + ["--out", str(tmp_path / "results")])
    assert stop.value.code == 2
    assert match in capsys.readouterr().err
    assert not (tmp_path / "results").exists()


def test_iqm_cuts_the_lowest_and_highest_quarter():
    assert iqm([0, 1, 2, 3, 100, 4, 5, 6]) == pytest.approx(np.mean([2, 3, 4, 5]))
    assert iqm([0.5]) == 0.5 and np.isnan(iqm([]))


def test_the_bootstrap_interval_brackets_the_iqm_and_shrinks_with_seeds():
    rng = np.random.default_rng(0)
    few, many = rng.uniform(0.4, 0.8, 5), rng.uniform(0.4, 0.8, 50)
    low, high = stratified_bootstrap_ci([few])
    assert low <= iqm(few) <= high
    low_many, high_many = stratified_bootstrap_ci([many])
    assert high_many - low_many < high - low
    assert stratified_bootstrap_ci([[0.3]]) == (0.3, 0.3)
    mean, band_low, band_high = mean_band(np.array([[0.0, 1.0], [1.0, 1.0]]))
    assert mean.tolist() == [0.5, 1.0] and band_low[1] == band_high[1] == 1.0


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
    assert table_csv(build_table(study, read_runs(study_dir))) == committed
