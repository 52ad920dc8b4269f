"""`marl-arm bench --plan`: the runs a study would train and the hours they would take."""
from __future__ import annotations

import json

from marl_arm.bench import plan_jobs
from marl_arm.bench.estimate import measured_rates, plan_summary
from marl_arm.cli import main as cli_main


def _committed_study(out, rate_dqn: float) -> None:
    """A study folder whose two dqn runs on state trained at `rate_dqn` and 2 * `rate_dqn`."""
    study = out / "done"
    study.mkdir(parents=True)
    (study / "meta.json").write_text(json.dumps(
        {"rows": {"dqn": {"algo": "dqn", "obs_type": "state", "model": "mlp"}}}))
    rows = [{"kind": "final", "label": "dqn", "frames": 1000, "wall_s": 1000 / rate}
            for rate in (rate_dqn, 2 * rate_dqn)]
    (study / "runs.jsonl").write_text("".join(json.dumps(r) + "\n" for r in rows))


def test_the_plan_prices_runs_at_the_speed_committed_runs_measured(tmp_path, monkeypatch):
    monkeypatch.setattr("marl_arm.bench.estimate.COMMITTED_RESULTS", str(tmp_path / "none"))
    _committed_study(tmp_path, rate_dqn=100.0)
    assert measured_rates(str(tmp_path)) == {("dqn", "state", "mlp", "float32"): (150.0, 2)}
    jobs = plan_jobs("replay", "smoke", 1, str(tmp_path))  # 4 dqn rows of 200 frames
    summary = plan_summary("replay", jobs, "smoke", str(tmp_path))
    assert summary.splitlines()[0].startswith("replay (smoke): 4 of 4 training runs to train "
                                              "(800 frames;")
    assert "dqn, state, mlp, float32: 4 runs, 800 frames; 150.0 frames/s measured over 2 " \
           "committed runs" in summary
    jobs = plan_jobs("pixel-recipe", "smoke", 1, str(tmp_path))
    assert "no committed run measured its speed" in plan_summary("pixel-recipe", jobs, "smoke",
                                                                 str(tmp_path))


def test_a_learner_unmeasured_in_a_setting_is_priced_by_another_learners_ratio(tmp_path,
                                                                              monkeypatch):
    """mappo measured on state at 50 frames/s; dqn at 150 on state and 15 on pixels: mappo on
    pixels is priced at 50 * 15 / 150 = 5 frames/s, and says how."""
    monkeypatch.setattr("marl_arm.bench.estimate.COMMITTED_RESULTS", str(tmp_path / "none"))
    pixels = {"obs_type": "pixels_proprio", "model": "cnn"}
    configs = {"dqn": {"algo": "dqn"}, "dqn pixels": {"algo": "dqn", **pixels},
               "mappo": {"algo": "mappo"}}
    rates = {"dqn": 150.0, "dqn pixels": 15.0, "mappo": 50.0}
    study = tmp_path / "done"
    study.mkdir()
    (study / "meta.json").write_text(json.dumps({"rows": configs}))
    (study / "runs.jsonl").write_text("".join(
        json.dumps({"kind": "final", "label": label, "frames": 1000, "wall_s": 1000 / rate})
        + "\n" for label, rate in rates.items()))
    jobs = plan_jobs("pixels", "smoke", 1, str(tmp_path))  # dqn and mappo, 200 frames each
    summary = plan_summary("pixels", jobs, "smoke", str(tmp_path))
    assert "dqn, pixels_proprio, cnn, float32: 1 runs, 200 frames; 15.0 frames/s measured" \
        in summary
    assert ("mappo, pixels_proprio, cnn, float32: 1 runs, 200 frames; 5.0 frames/s estimated "
            "(mappo's state, mlp, float32 rate times dqn's ratio between the two settings)") \
        in summary


def test_bench_plan_trains_nothing(tmp_path, capsys):
    cli_main(["bench", "replay", "--profile", "smoke", "--out", str(tmp_path), "--plan"])
    assert "replay (smoke): 4 of 4 training runs to train" in capsys.readouterr().out
    assert not (tmp_path / "replay").exists()
