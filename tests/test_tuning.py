"""The tuning protocol: the sweep's pick rule on data whose answer is known, and the tuned studies
training with the picks."""
from __future__ import annotations

import json
import os
import shutil

import pytest

from conftest import write_picks
from marl_arm.bench import BenchOptions, plan_jobs, run_study
from marl_arm.bench.studies.sweep import GRID
from marl_arm.bench.studies.sweep import STUDY as SWEEP
from marl_arm.bench.tables import group_rows
from marl_arm.bench.tuning import PICK_TOLERANCE, pick_configurations, read_picks

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def _final(label: str, columns: dict, seed: int, success: float, minutes: float) -> dict:
    return {"kind": "final", "label": label, "columns": columns, "seed": seed,
            "success_rate": success, "wall_s": 60 * minutes}


def _point(algo: str, lr: float, n_steps: int, successes: list, minutes: float) -> list[dict]:
    columns = {"algo": algo, "lr": lr, "n_steps": n_steps}
    return [_final(f"{algo} lr={lr:g} n_steps={n_steps}", columns, seed, success, minutes)
            for seed, success in enumerate(successes)]


def test_the_best_point_is_picked_and_a_tie_goes_to_the_first_in_the_grid():
    rows = (_point("dqn", 1e-3, 1, [0.9, 0.9, 0.9], 2.0)
            + _point("dqn", 3e-4, 1, [0.6, 0.6, 0.6], 2.0)
            + _point("dqn", 3e-4, 3, [0.9 - PICK_TOLERANCE / 2] * 3, 9.0)  # tied, earlier
            + _point("vdn", 3e-3, 3, [0.5, 0.5, 0.5], 1.0)
            + _point("vdn", 3e-4, 1, [0.8, 0.8, 0.8], 9.0))
    picks = pick_configurations(group_rows(rows), GRID)
    assert picks["dqn"]["fields"] == {"lr": 3e-4, "n_steps": 3}  # not the slightly better one
    assert picks["vdn"]["fields"] == {"lr": 3e-4, "n_steps": 1}  # far better, though slower
    assert set(picks) == {"dqn", "vdn"}  # an algorithm without points gets no pick


def test_a_point_exactly_the_tolerance_below_the_best_is_tied_whatever_the_rounding():
    # IQMs 0.48666... and 0.50666...: 0.02 apart, a hair more than 0.02 in floating point
    rows = (_point("dqn", 3e-4, 1, [0.37, 0.86, 0.23], 2.0)
            + _point("dqn", 1e-3, 1, [0.39, 0.88, 0.25], 2.0))
    assert PICK_TOLERANCE == 0.02
    assert pick_configurations(group_rows(rows), GRID)["dqn"]["fields"] == {"lr": 3e-4,
                                                                            "n_steps": 1}


def test_every_algorithm_gets_the_same_search_budget():
    labels = [spec.label for spec in SWEEP.rows("quick")]
    assert len(labels) == len(set(labels)) == 6 * len(GRID)
    for fields in GRID.values():
        assert fields["lr"] == (3e-4, 1e-3, 3e-3) and len(fields) == 2
    assert SWEEP.budget("quick").seeds >= 3


def test_a_tuned_study_trains_with_the_picks_and_its_rows_own_fields_win(tmp_path):
    write_picks(tmp_path, {"dqn": {"lr": 3e-3, "n_steps": 3, "replay": True}})
    jobs = plan_jobs("replay", "quick", 1, str(tmp_path))
    trained = {job["label"]: job["train"] for job in jobs if job["kind"] == "train"}
    assert {train["lr"] for train in trained.values()} == {3e-3}
    assert {train["n_steps"] for train in trained.values()} == {3}
    assert trained["no replay"]["replay"] is False  # the row's own field over the pick
    smoke = [job for job in plan_jobs("replay", "smoke", 1, str(tmp_path))
             if job["kind"] == "train"]  # smoke keeps the defaults
    assert all("n_steps" not in job["train"] for job in smoke)


def test_a_tuned_study_without_a_pick_for_its_algorithm_is_refused(tmp_path):
    write_picks(tmp_path, {"dqn": {"lr": 1e-3}, "iql": {}})
    with pytest.raises(ValueError, match=r"needs the sweep's picks for \['iql', 'ppo'\]"):
        read_picks(str(tmp_path), "action-space", ["dqn", "ppo", "iql"])


def test_the_picks_of_a_smoke_sweep_tune_nothing(tmp_path):
    write_picks(tmp_path, {"dqn": {"lr": 1e-3}}, profile="smoke")
    with pytest.raises(ValueError, match="comes from its 'smoke' profile"):
        read_picks(str(tmp_path), "replay", ["dqn"])


def test_the_picks_of_a_sweep_with_an_unfinished_run_tune_nothing(tmp_path):
    """A point scored on the seeds that did not diverge would favour unstable settings."""
    write_picks(tmp_path, {"dqn": {"lr": 1e-3}})
    meta = tmp_path / "sweep" / "meta.json"
    meta.write_text(json.dumps({**json.loads(meta.read_text()), "unfinished_runs": [
        {"label": "dqn lr=3e-3", "seed": 2, "reason": "the loss became nan at frame 800"}]}))
    with pytest.raises(ValueError, match=r"the sweep has runs that did not finish \('dqn "
                                         r"lr=3e-3' seed 2\): run `marl-arm bench sweep"):
        read_picks(str(tmp_path), "replay", ["dqn"])


def test_the_sweeps_table_states_its_picks_and_the_other_studies_read_them(tmp_path):
    from marl_arm.bench.records import read_runs

    committed = os.path.join(REPO, "results", "sweep")
    groups = group_rows(read_runs(committed))
    written = json.loads(open(os.path.join(committed, "picks.json")).read())["picks"]
    # a pick for every algorithm the committed sweep has trained (all of GRID once it is whole)
    swept = {g.columns["algo"] for g in groups if g.kind == "learned"}
    assert set(written) == swept and swept <= set(GRID) and "dqn" in swept
    assert written == pick_configurations(groups, GRID)  # the committed file is the rule's
    note = SWEEP.notes[-1](groups)
    assert note.startswith("Picks (") and all(f"{algo}: lr " in note for algo in swept)
    (tmp_path / "sweep").mkdir()
    for name in ("picks.json", "meta.json"):
        shutil.copy(os.path.join(committed, name), tmp_path / "sweep")
    assert read_picks(str(tmp_path), "action-space", ["dqn"]) == {"dqn": written["dqn"]["fields"]}


def test_the_picks_tune_the_state_rows_only(tmp_path):
    """The sweep is on state: a tuned study's pixel rows keep their recipe's learning rate."""
    write_picks(tmp_path, {"dqn": {"lr": 3e-3}, "vdn": {"lr": 3e-3}})
    trained = [job["train"] for job in plan_jobs("headline", "quick", 1, str(tmp_path))
               if job["kind"] == "train"]
    assert {t["obs_type"]: t.get("lr") for t in trained} == {"state": 3e-3,
                                                              "pixels": None}


@pytest.mark.parametrize("first_seed,says", [
    (2_000_000, "validation episodes from seed 2,000,000, not the held-out episodes"),
    (1_000_000, "episodes from seed 1,000,000; the sweep now chooses on validation episodes")])
def test_the_sweeps_note_names_the_episodes_its_runs_were_evaluated_on(first_seed, says):
    """The note reads the runs' own first evaluation seed: a table of runs from before the
    sweep chose on validation episodes does not claim it did."""
    from marl_arm.bench.studies.sweep import evaluations_note

    rows = [{**row, "first_seed": first_seed}
            for row in _point("dqn", 1e-3, 1, [0.9, 0.9, 0.9], 2.0)]
    assert says in evaluations_note(group_rows(rows))


def test_the_sweeps_table_calls_its_episodes_validation_episodes_and_the_others_held_out():
    """The sweep's runs are evaluated on the validation episodes: its table's success note
    (and the axis labels its plots take from the table) say so, a tuned study's say held-out."""
    from marl_arm.bench.studies import get_study
    from marl_arm.bench.tables import build_table

    rows = _point("dqn", 1e-3, 1, [0.9, 0.9, 0.9], 2.0)
    for study, episodes in (("sweep", "validation"), ("action-space", "held-out")):
        table = build_table(get_study(study), rows)
        assert table.episodes == episodes
        assert f"final evaluation on the {episodes} episodes" in table.notes[0]


@pytest.mark.parametrize("evidence,says", [
    ({"points": 4}, "dqn: picked among 4 of its 6 grid points"),
    ({"seeds": 1}, "dqn: picked on 1 seeds a point, not 3"),
    ({"first_seeds": [1_000_000]}, "dqn: picked on episodes from seed 1,000,000, not the "
                                   "sweep's from 2,000,000")])
def test_a_pick_made_on_part_of_the_evidence_is_refused_to_a_study_that_trains(
        tmp_path, capsys, evidence, says):
    """A pick among part of the grid (`--rows`), at fewer seeds (`--seeds 1`) or on the
    held-out episodes the tuned studies report is no tuning: training refuses it by name, while
    `--plan` and `--status` (which train nothing) still read it and warn."""
    write_picks(tmp_path, {"dqn": {"lr": 1e-3}}, **evidence)
    with pytest.raises(ValueError, match=r"has unsound ones \(" + says.replace("(", r"\(")):
        read_picks(str(tmp_path), "replay", ["dqn"], strict=True)
    assert read_picks(str(tmp_path), "replay", ["dqn"]) == {"dqn": {"lr": 1e-3}}
    assert says in capsys.readouterr().err
    with pytest.raises(ValueError, match="unsound"):  # before it trains anything
        run_study("replay", BenchOptions(study="replay", profile="quick", out=str(tmp_path)),
                  "marl-arm bench replay")
    assert not (tmp_path / "replay").exists()


def test_a_pick_records_what_it_was_chosen_among():
    rows = [{**row, "first_seed": 2_000_000}
            for row in (_point("dqn", 1e-3, 1, [0.9, 0.9, 0.9], 2.0)
                        + _point("dqn", 3e-4, 1, [0.6, 0.6], 2.0))]
    evidence = pick_configurations(group_rows(rows), GRID)["dqn"]["evidence"]
    assert evidence == {"points": 2, "grid_points": 6, "seeds": 2, "first_seeds": [2_000_000]}


def test_the_tuned_runs_train_other_seeds_than_the_sweep_that_picked_for_them(tmp_path):
    """The sweep's runs are the ones its pick favoured; a tuned study reporting them (or their
    seeds' exact reruns) would carry that luck into its table. Rows that take no pick (the
    headline's pixel rows) keep seeds 0-4, the pixel studies' runs."""
    from marl_arm.bench.studies import STUDIES
    from marl_arm.bench.tuning import TUNED_FIRST_SEED

    write_picks(tmp_path, {algo: {"lr": 1e-3} for algo in GRID})
    sweep_seeds = {job["seed"] for job in plan_jobs("sweep", "quick", None, str(tmp_path))
                   if job["kind"] == "train"}
    assert sweep_seeds == {0, 1, 2}
    for name, study in STUDIES.items():
        if study.tuned:
            trained = [job for job in plan_jobs(name, "quick", None, str(tmp_path))
                       if job["kind"] == "train"]
            seeds = {job["seed"] for job in trained if job["train"]["obs_type"] == "state"}
            assert seeds == set(range(TUNED_FIRST_SEED, TUNED_FIRST_SEED + 5)), name
            assert {job["seed"] for job in trained
                    if job["train"]["obs_type"] != "state"} <= set(range(5))
