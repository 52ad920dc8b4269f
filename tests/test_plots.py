"""The question plots: success and convergence against a numeric column (`lines_against`, and
one panel per learner: `panels_against`), and the rows' intervals beside their probabilities of
improvement (`improvement_chart`), drawn from hand-made `runs.jsonl` rows whose figures are
known."""
from __future__ import annotations

import os

import numpy as np
import pytest

from marl_arm.bench import plots
from marl_arm.bench.plots import (
    MAX_CURVES,
    improvement_chart,
    learning_curves,
    lines,
    lines_against,
    panels_against,
)
from marl_arm.bench.stats import improvement_matrix, probability_of_improvement
from marl_arm.bench.studies import get_study
from marl_arm.bench.study import Budget, Study
from marl_arm.bench.tables import ROW, SUCCESS, build_table, group_rows

PNG = b"\x89PNG\r\n\x1a\n"
BUDGET = 4000  # frames per run


def _learned(label: str, columns: dict, algo: str, finals: list[float],
             converged_at: list[int | None]) -> list[dict]:
    """The rows of one learned table row: per seed an eval curve every 1000 frames that jumps
    to success 0.9 at `converged_at` (None: stays at 0.1), then its final row."""
    rows = []
    for seed, (final, at) in enumerate(zip(finals, converged_at)):
        base = {"study": "s", "label": label, "seed": seed, "columns": columns, "paper": {}}
        rows += [{**base, "kind": "eval", "frames": frames, "wall_s": frames / 100.0,
                  "success_rate": 0.9 if at is not None and frames >= at else 0.1}
                 for frames in range(1000, BUDGET + 1, 1000)]
        rows.append({**base, "kind": "final", "frames": BUDGET, "wall_s": BUDGET / 100.0,
                     "success_rate": final, "mean_success_steps": 10.0, "algo": algo})
    return rows


def _baseline(label: str, columns: dict, successes: int, episodes: int = 20) -> list[dict]:
    episode_successes = [1] * successes + [0] * (episodes - successes)
    return [{"study": "s", "label": label, "seed": 0, "columns": columns, "paper": {},
             "kind": "baseline", "frames": 0, "wall_s": 0.0,
             "success_rate": successes / episodes, "episode_successes": episode_successes,
             "mean_success_steps": 12.0}]


def _joints_rows(baselines_per_x: bool) -> list[dict]:
    """dqn and vdn at m = 3 then m = 2 (out of order on purpose), and the baselines."""
    rows = []
    for m, dqn_finals, vdn_finals in ((3, [0.5, 0.6, 0.7], [0.2, 0.3, 0.4]),
                                      (2, [0.8, 0.9, 0.7], [0.9, 0.9, 0.9])):
        rows += _learned(f"dqn m={m}", {"joints": m, "scheme": "single"}, "dqn", dqn_finals,
                         [2000, 4000, None] if m == 2 else [None, None, None])
        rows += _learned(f"vdn m={m}", {"joints": m, "scheme": "joint-as-agent"}, "vdn",
                         vdn_finals, [1000, 1000, 3000])
    for m in (2, 3) if baselines_per_x else (None,):
        columns = {} if m is None else {"joints": m}
        rows += _baseline("scripted", columns, 18) + _baseline("random", columns, 1)
    return rows


def _groups_and_table(rows: list[dict]):
    study = Study("s", "a study", {"smoke": Budget(1, 1, 1, {})}, lambda profile: [],
                  (ROW, SUCCESS))
    return group_rows(rows), build_table(study, rows)


def test_lines_give_one_line_per_scheme_and_learner_in_increasing_x():
    groups, _ = _groups_and_table(_joints_rows(baselines_per_x=True))
    found = lines(groups, "joints", "scheme")
    assert list(found) == ["single (dqn)", "joint-as-agent (vdn)"]  # baselines have no line
    single, team = found["single (dqn)"], found["joint-as-agent (vdn)"]
    assert single.x.tolist() == team.x.tolist() == [2.0, 3.0]
    # 3 seeds: the IQM cuts nothing, so it is the mean
    assert single.success[:, 0] == pytest.approx([0.8, 0.6])
    assert np.all(single.success[:, 1] <= single.success[:, 0])
    assert np.all(single.success[:, 0] <= single.success[:, 2])
    # m=2: two of three seeds converged, at 2000 and 4000 frames; m=3: none did
    assert single.frames_to[0] == 3000 and np.isnan(single.frames_to[1])
    assert single.reached.tolist() == [2, 0] and single.seeds.tolist() == [3, 3]
    assert team.frames_to.tolist() == [1000, 1000] and team.reached.tolist() == [3, 3]


@pytest.mark.parametrize("baselines_per_x,log_x", [(True, False), (False, True)])
def test_lines_against_draws_both_panels_into_a_png(tmp_path, baselines_per_x, log_x):
    groups, table = _groups_and_table(_joints_rows(baselines_per_x))
    draw = lines_against("joints", "scheme", "number of joints", log_x=log_x)
    path = draw(groups, table, "Scaling", str(tmp_path / "plots" / "joints.png"))
    assert path == str(tmp_path / "plots" / "joints.png")
    assert (tmp_path / "plots" / "joints.png").read_bytes()[:8] == PNG
    assert not (tmp_path / "plots" / "joints.png.tmp.png").exists()  # saved atomically


def test_panels_against_draws_one_panel_per_learner_and_stars_the_marked_point(tmp_path,
                                                                             monkeypatch):
    """The sweep's figure: dqn and vdn at two learning rates and two knob values each; the
    panel of each learner has its two lines, and the star sits on the marked point."""
    rows = []
    for algo, finals in (("dqn", (0.5, 0.6, 0.9, 0.7)), ("vdn", (0.2, 0.95, 0.4, 0.3))):
        for k, (lr, knob) in enumerate(((1e-3, "n=1"), (3e-3, "n=1"), (1e-3, "n=3"),
                                        (3e-3, "n=3"))):
            rows += _learned(f"{algo} {lr} {knob}", {"algo": algo, "lr": lr, "knob": knob},
                             algo, [finals[k]] * 3, [1000, 2000, None])
    rows += _baseline("scripted", {}, 18)
    groups, table = _groups_and_table(rows)
    drawn = []
    save = plots._save
    monkeypatch.setattr(plots, "_save", lambda figure, path, *layout, **options:
                        drawn.append(figure) or save(figure, path, *layout, **options))
    draw = panels_against("lr", "knob", "algo", "lr", log_x=True,
                          marked=lambda groups: {"dqn": (1e-3, "n=3"), "vdn": (3e-3, "n=1")})
    path = draw(groups, table, "Sweep", str(tmp_path / "sweep.png"))
    assert open(path, "rb").read()[:8] == PNG
    axes = {axis.get_title(): axis for axis in drawn[0].axes if axis.get_title()}
    assert set(axes) == {"dqn", "vdn"}
    for algo, (x, y) in (("dqn", (1e-3, 0.9)), ("vdn", (3e-3, 0.95))):
        lines_drawn = axes[algo].get_lines()
        assert [line.get_label() for line in lines_drawn
                if line.get_label().startswith("n=")] == ["n=1", "n=3"]
        stars = [line for line in lines_drawn if line.get_marker() == "*"]
        assert len(stars) == 1
        assert stars[0].get_xdata().tolist() == [x]
        assert stars[0].get_ydata().tolist() == pytest.approx([y])
    # one success axis for both panels, from a tenth below the lowest interval (0.2) to 1
    assert axes["dqn"].get_ylim() == axes["vdn"].get_ylim() == pytest.approx((0.1, 1.02))


@pytest.mark.parametrize("lowest,floor", [(0.93, 0.7), (0.55, 0.4), (0.05, -0.02)])
def test_the_sweeps_success_axis_starts_below_its_lowest_interval(lowest, floor):
    """Points near 1.0 get an axis from 0.7 (the 80% line in view), not from 0."""
    line = plots.Line(x=np.array([1.0, 2.0]), success=np.array([[0.99, 0.97, 1.0],
                                                                [0.95, lowest, 0.98]]),
                      frames_to=np.array([1.0, 1.0]), reached=np.array([3, 3]),
                      seeds=np.array([3, 3]), budget=np.array([4000.0, 4000.0]))
    assert plots._success_floor([line]) == pytest.approx(floor)


def test_learning_curves_past_the_legible_count_get_one_panel_per_learner(tmp_path,
                                                                         monkeypatch):
    rows = []
    for algo in ("dqn", "vdn"):
        for k in range(MAX_CURVES // 2 + 1):  # MAX_CURVES + 2 rows in all
            rows += _learned(f"{algo} point={k}", {"algo": algo}, algo, [0.5] * 3,
                             [1000, 2000, None])
    groups, table = _groups_and_table(rows)
    drawn = []
    save = plots._save
    monkeypatch.setattr(plots, "_save", lambda figure, path, *layout, **options:
                        drawn.append(figure) or save(figure, path, *layout, **options))
    learning_curves(groups, table, "Sweep", str(tmp_path / "curves.png"))
    panels = [axis for axis in drawn[0].axes if axis.get_title()]
    assert [axis.get_title() for axis in panels] == ["dqn", "vdn"]
    labelled = [line.get_label() for line in panels[0].get_lines()
                if line.get_label().startswith("point=")]
    assert labelled == [f"point={k} (3 seeds)" for k in range(MAX_CURVES // 2 + 1)]
    learning_curves(groups[:MAX_CURVES], table, "Few", str(tmp_path / "few.png"))
    assert not any(axis.get_title() for axis in drawn[1].axes)  # frames and wall clock


def test_a_row_that_wins_on_every_seed_has_probability_one_of_improving():
    winner, loser, mixed = [0.9, 0.8, 0.95], [0.1, 0.2, 0.3], [0.5, 0.85, 0.15]
    points, low, high = improvement_matrix([winner, loser, mixed])
    assert np.isnan(np.diag(points)).all()
    assert points[0, 1] == low[0, 1] == high[0, 1] == 1.0
    assert points[1, 0] == 0.0
    # mixed beats loser in 3 + 3 + 1 of the 9 pairs, winner beats mixed in 3 + 2 + 3
    assert points[2, 1] == pytest.approx(7 / 9) and points[0, 2] == pytest.approx(8 / 9)
    off_diagonal = ~np.eye(3, dtype=bool)
    assert (points + points.T)[off_diagonal] == pytest.approx(1.0)  # no ties
    assert np.all(low[off_diagonal] <= points[off_diagonal])
    assert np.all(points[off_diagonal] <= high[off_diagonal])
    for i, j in ((1, 0), (2, 0), (2, 1)):  # the mirrored triangle agrees with a direct call
        assert points[i, j] == pytest.approx(
            probability_of_improvement([winner, loser, mixed][i], [winner, loser, mixed][j])[0])


def test_ties_count_half_in_the_improvement_matrix():
    points, _, _ = improvement_matrix([[0.5, 0.5], [0.5, 0.5]])
    assert points[0, 1] == points[1, 0] == 0.5


def test_the_improvement_chart_is_drawn_into_a_png(tmp_path):
    rows = (_learned("dqn", {"scheme": "single"}, "dqn", [0.9, 0.8, 0.95], [1000, 2000, 3000])
            + _learned("ppo", {"scheme": "vectorized"}, "ppo", [0.1, 0.2, 0.3], [None] * 3)
            + _learned("vdn", {"scheme": "joint-as-agent"}, "vdn", [0.5, 0.85, 0.15],
                       [None, 2000, None])
            + _baseline("scripted", {}, 19))
    groups, table = _groups_and_table(rows)
    path = improvement_chart(groups, table, "Action space", str(tmp_path / "improvement.png"))
    assert (tmp_path / "improvement.png").read_bytes()[:8] == PNG and path.endswith(".png")


@pytest.mark.parametrize("study,plot", [("joints", "joints.png"),
                                        ("action-space", "improvement.png")])
def test_the_studies_draw_their_question_plot_beside_the_default_ones(study, plot):
    assert [name for name, _ in get_study(study).plots] == [
        "learning_curves.png", "success.png", plot]


def test_the_headline_draws_the_papers_success_beside_the_convergence_line(tmp_path,
                                                                          monkeypatch):
    """Both headline plots draw a labelled line at 80% and one at the paper's 92.37%."""
    import marl_arm.bench.plots as plots

    drawn = {}

    def keep_lines(figure, path, *layout, **options):
        drawn[os.path.basename(path)] = {
            (line.get_label(), float(np.ravel(line.get_ydata() if "curves" in path
                                              else line.get_xdata())[0]))
            for axis in figure.axes for line in axis.get_lines()
            if not line.get_label().startswith("_") and "seeds" not in line.get_label()}
        return path

    monkeypatch.setattr(plots, "_save", keep_lines)
    study = get_study("headline")
    rows = _learned("dqn, image, cube", {"algo": "dqn"}, "dqn", [0.9, 0.95, 0.96],
                    [2000, 2000, 3000]) + _baseline("scripted", {}, 18)
    groups, table = group_rows(rows), build_table(study, rows)
    for name, draw in study.plots:
        draw(groups, table, study.title, str(tmp_path / name))
    expected = {("80%: converged", 0.8), ("the paper's 92.37%", 0.9237)}
    assert drawn == {"learning_curves.png": expected, "success.png": expected}
