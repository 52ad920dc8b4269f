"""`marl-arm bench --plan`: the runs a study would train and the hours they would take."""
from __future__ import annotations

import json
import os

from marl_arm.bench import plan_jobs
from marl_arm.bench.estimate import measured_rates, plan_summary
from marl_arm.bench.reuse import DERIVED_FROM
from marl_arm.cli import main as cli_main
from marl_arm.trainers import TrainConfig


def _committed_study(out, configs: dict, rates: dict) -> None:
    """A study folder whose row `label` (trained as `configs[label]`) finished one run at each
    of `rates[label]`'s frames/s, each a `result.json` as the runner writes it."""
    for label, label_rates in rates.items():
        config = TrainConfig.from_options(**configs[label]).to_dict()
        for index, rate in enumerate(label_rates):
            run = out / "done" / "runs" / "quick" / f"{label.replace(' ', '_')}-seed{index}"
            run.mkdir(parents=True)
            (run / "result.json").write_text(json.dumps(
                {"config": config, "frames": 1000, "train_wall_s": 1000 / rate}))


def test_the_plan_prices_runs_at_the_speed_committed_runs_measured(tmp_path, monkeypatch):
    monkeypatch.setattr("marl_arm.bench.estimate.COMMITTED_RESULTS", str(tmp_path / "none"))
    jobs = plan_jobs("replay", "smoke", 1, str(tmp_path))  # 4 dqn rows of 200 frames, batch 16
    dqn = next(job["train"] for job in jobs if job["kind"] == "train")
    _committed_study(tmp_path, {"dqn": dqn}, {"dqn": (100.0, 200.0)})
    assert measured_rates(str(tmp_path)) == {
        (("dqn", 16), ("state", "mlp", "float32", False, False)): (150.0, 2, False)}
    summary = plan_summary("replay", jobs, "smoke", str(tmp_path))
    assert summary.splitlines()[0].startswith("replay (smoke): 4 of 4 training runs to train "
                                              "(800 frames;")
    assert ("dqn at batch 16, state, mlp, float32: 4 runs, 800 frames; 150.0 frames/s measured "
            "over 2 committed runs, trained with older code") in summary
    jobs = plan_jobs("pixel-recipe", "smoke", 1, str(tmp_path))
    summary = plan_summary("pixel-recipe", jobs, "smoke", str(tmp_path))
    assert "no committed run measured its speed" in summary
    assert summary.endswith("total: no estimate: no finished run measured the speed of any "
                            "of these")


def test_a_taken_result_and_a_baseline_are_not_measurements(tmp_path):
    """A result taken from another study's run is that run's measurement, counted once; a
    baseline's result trained nothing."""
    train = next(job["train"] for job in plan_jobs("replay", "smoke", 1, str(tmp_path))
                 if job["kind"] == "train")
    _committed_study(tmp_path, {"dqn": train, "copy": train}, {"dqn": (100.0,), "copy": (1.0,)})
    copy = tmp_path / "done" / "runs" / "quick" / "copy-seed0" / "result.json"
    copy.write_text(json.dumps({**json.loads(copy.read_text()), DERIVED_FROM: "elsewhere"}))
    baseline = tmp_path / "done" / "runs" / "quick" / "baseline-scripted" / "result.json"
    baseline.parent.mkdir()
    baseline.write_text(json.dumps({"final": {"success_rate": 0.9}}))
    assert list(measured_rates(str(tmp_path)).values()) == [(100.0, 1, False)]


def test_a_learner_unmeasured_in_a_setting_is_priced_by_another_learners_ratio(tmp_path,
                                                                              monkeypatch):
    """mappo measured on state at 50 frames/s; dqn at 150 on state and 15 on pixels, at the
    pixels study's batches: mappo on pixels is priced at 50 * 15 / 150 = 5 frames/s, and says
    how; dqn on pixels at a batch no committed run learnt from is not priced at another's."""
    monkeypatch.setattr("marl_arm.bench.estimate.COMMITTED_RESULTS", str(tmp_path / "none"))
    jobs = plan_jobs("pixels", "smoke", 1, str(tmp_path))  # dqn and mappo, 200 frames each
    pixels = {job["train"]["algo"]: job["train"] for job in jobs if job["kind"] == "train"}
    state = {algo: {**train, "obs_type": "state", "model": "mlp", "wrist_camera": False,
                    "augment_pad": 0}
             for algo, train in pixels.items()}
    _committed_study(tmp_path, {"dqn": state["dqn"], "dqn pixels": pixels["dqn"],
                                "mappo": state["mappo"]},
                     {"dqn": (150.0,), "dqn pixels": (15.0,), "mappo": (50.0,)})
    summary = plan_summary("pixels", jobs, "smoke", str(tmp_path))
    assert "dqn at batch 64, pixels, cnn, float32, wrist camera: 1 runs, 200 frames; 15.0 " \
        "frames/s measured" in summary
    assert ("mappo at batch 4, pixels, cnn, float32, wrist camera: 1 runs, 200 frames; 5.0 "
            "frames/s estimated (its state, mlp, float32 rate times dqn at batch 64's ratio "
            "between the two settings)") in summary
    pixels["dqn"]["batch_size"] = 32
    summary = plan_summary("pixels", jobs, "smoke", str(tmp_path))
    assert ("dqn at batch 32, pixels, cnn, float32, wrist camera: 1 runs, 200 frames; no "
            "committed run measured its speed") in summary


def test_a_wrist_camera_run_is_not_priced_at_the_fixed_cameras_rate(tmp_path, monkeypatch):
    """The wrist camera renders a second image a step: dqn measured on the fixed camera alone
    prices no run with the wrist camera, and says it has no measurement."""
    monkeypatch.setattr("marl_arm.bench.estimate.COMMITTED_RESULTS", str(tmp_path / "none"))
    jobs = [job for job in plan_jobs("pixels", "smoke", 1, str(tmp_path))
            if job["kind"] == "train" and job["train"]["algo"] == "dqn"]
    assert jobs[0]["train"]["wrist_camera"] is True
    _committed_study(tmp_path, {"dqn pixels": {**jobs[0]["train"], "wrist_camera": False}},
                     {"dqn pixels": (15.0,)})
    assert ("dqn at batch 64, pixels, cnn, float32, wrist camera: 1 runs, 200 frames; no "
            "committed run measured its speed") in plan_summary("pixels", jobs, "smoke",
                                                               str(tmp_path))


def test_bench_plan_trains_nothing(tmp_path, capsys):
    cli_main(["bench", "replay", "--profile", "smoke", "--out", str(tmp_path), "--plan"])
    assert "replay (smoke): 4 of 4 training runs to train" in capsys.readouterr().out
    assert not (tmp_path / "replay").exists()


def test_runs_of_the_current_code_price_the_plan_before_stale_ones(tmp_path, monkeypatch):
    """Two finished dqn runs at 100 frames/s trained with older code and one at 400 with the
    current code: the plan prices at 400 (older trainers do not say what the current ones
    cost); with no current run, at the stale runs' median."""
    from marl_arm.provenance import code_hash

    monkeypatch.setattr("marl_arm.bench.estimate.COMMITTED_RESULTS", str(tmp_path / "none"))
    train = next(job["train"] for job in plan_jobs("replay", "smoke", 1, str(tmp_path))
                 if job["kind"] == "train")
    _committed_study(tmp_path, {"old": train, "new": train}, {"old": (100.0, 100.0),
                                                              "new": (400.0,)})
    runs = tmp_path / "done" / "runs" / "quick"
    for run, trained_with in (("old-seed0", "0" * 64), ("old-seed1", "0" * 64),
                              ("new-seed0", code_hash("dqn"))):
        result = json.loads((runs / run / "result.json").read_text())
        (runs / run / "result.json").write_text(json.dumps({**result,
                                                            "code_hash": trained_with}))
    assert list(measured_rates(str(tmp_path)).values()) == [(400.0, 1, True)]
    (runs / "new-seed0" / "result.json").unlink()
    assert list(measured_rates(str(tmp_path)).values()) == [(100.0, 2, False)]


def test_a_result_that_is_not_json_is_named_and_a_vanished_one_skipped(tmp_path, monkeypatch):
    """A torn or hand-broken `result.json` stops `--plan` with its path; one moved aside by
    another invocation's `--rerun-stale` after the listing is not a measurement."""
    import glob

    import pytest

    from marl_arm.bench.jobs import finished_result, read_result

    job = next(job for job in plan_jobs("replay", "smoke", 1, str(tmp_path))
               if job["kind"] == "train")
    _committed_study(tmp_path, {"dqn": job["train"]}, {"dqn": (100.0,)})
    broken = tmp_path / "done" / "runs" / "quick" / "dqn-seed0" / "result.json"
    broken.write_text('{"config": ')
    with pytest.raises(ValueError, match=f"{broken} is not JSON .*: move it aside"):
        measured_rates(str(tmp_path))
    listed = glob.glob(str(tmp_path / "*" / "runs" / "*" / "*" / "result.json"))
    broken.unlink()  # listed, then moved aside before it is read
    monkeypatch.setattr("marl_arm.bench.estimate.glob.glob", lambda pattern: listed)
    assert measured_rates(str(tmp_path)) == {}
    monkeypatch.undo()
    assert finished_result(job) is None  # never ran
    os.makedirs(job["run_dir"])
    with open(os.path.join(job["run_dir"], "result.json"), "w") as stream:
        stream.write("not json")
    with pytest.raises(ValueError, match="result.json is not JSON .*: move it aside"):
        read_result(job)
