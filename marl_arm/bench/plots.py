"""The study plots: learning curves (mean over seeds with a 95% bootstrap band), the table chart,
success and convergence against a numeric column (`lines_against`, or one panel per learner:
`panels_against`), and the rows' intervals
beside their probabilities of improvement (`improvement_chart`).

Every figure is drawn from `runs.jsonl` rows (through `tables.group_rows`) and written atomically;
each has the signature `draw(groups, table, title, path) -> path` that a study's `plots` name.
"""
from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np

from marl_arm.bench.stats import improvement_matrix, mean_band
from marl_arm.bench.tables import CONVERGED_SUCCESS, RowGroup, Table, median

SCRIPTED = "scripted"  # the baseline drawn as the reference: the best hand-written controller
# (success rate, legend label) of the dotted lines the learning curves and table chart draw; a
# study adds its own (the headline: the paper's success) by `functools.partial`
CONVERGED_LINE = ((CONVERGED_SUCCESS, f"{CONVERGED_SUCCESS:.0%}: converged"),)
_TARGET_STYLES = ({"color": "grey", "linestyle": ":"}, {"color": "tab:red", "linestyle": "--"})


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(figure, path: str, title: str | None = None, title_size: float | None = None,
          rect: tuple | None = None) -> str:
    """Title `figure` (a suptitle, if `title`), lay it out within `rect` (figure fractions, default
    all of it), write it to `path` atomically and close it; returns `path`."""
    if title is not None:
        figure.suptitle(title, fontsize=title_size)
    figure.tight_layout(rect=rect)
    os.makedirs(os.path.dirname(path), exist_ok=True)
    temp = path + ".tmp.png"
    figure.savefig(temp, dpi=110)
    os.replace(temp, path)
    _pyplot().close(figure)
    return path


def _seeds(count: int) -> str:
    return f"{count} seed" if count == 1 else f"{count} seeds"


def _aligned_curves(group: RowGroup) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """(frames, wall_s, success) of shape (points,), (seeds, points), (seeds, points): the
    evaluation points every seed reached."""
    curves = [c for c in group.curves.values() if c]
    if not curves:
        return None
    points = min(len(c) for c in curves)
    frames = np.array([r["frames"] for r in curves[0][:points]], dtype=float)
    wall = np.array([[r["wall_s"] for r in c[:points]] for c in curves], dtype=float)
    success = np.array([[r["success_rate"] for r in c[:points]] for c in curves], dtype=float)
    return frames, wall, success


def _draw_targets(axis, targets: tuple, vertical: bool = False) -> None:
    """One labelled line per (success rate, label) of `targets`, across the success axis."""
    for k, (rate, label) in enumerate(targets):
        draw = axis.axvline if vertical else axis.axhline
        draw(rate, linewidth=1, label=label, **_TARGET_STYLES[k % len(_TARGET_STYLES)])


MAX_CURVES = 10  # learned rows one pair of axes shows legibly; more: one panel per learner


def learning_curves(groups: list[RowGroup], table: Table, title: str, path: str,
                    targets: tuple = CONVERGED_LINE) -> str:
    """Success rate against frames and against wall clock, one line per learned row; past
    `MAX_CURVES` rows, against frames in one panel per learner (`_learning_curves_by_algo`)."""
    plt = _pyplot()
    if sum(g.kind == "learned" and _aligned_curves(g) is not None
           for g in groups) > MAX_CURVES:
        return _learning_curves_by_algo(plt, groups, title, path, targets, table.episodes)
    figure, (by_frames, by_time) = plt.subplots(1, 2, figsize=(11, 4.2), sharey=True)
    colours = plt.get_cmap("tab10")
    for k, group in enumerate(g for g in groups if g.kind == "learned"):
        aligned = _aligned_curves(group)
        if aligned is None:
            continue
        frames, wall, success = aligned
        mean, low, high = mean_band(success)
        minutes = wall.mean(axis=0) / 60
        label = f"{group.label} ({_seeds(success.shape[0])})"
        for axis, x in ((by_frames, frames), (by_time, minutes)):
            axis.plot(x, mean, marker="o", markersize=3, color=colours(k % 10), label=label)
            axis.fill_between(x, low, high, color=colours(k % 10), alpha=0.18, linewidth=0)
    by_frames.set_xlabel("environment frames")
    by_time.set_xlabel("wall clock (minutes, mean over seeds)")
    by_frames.set_ylabel(f"{table.episodes} success rate")
    for axis in (by_frames, by_time):
        _draw_targets(axis, targets)
        axis.set_ylim(-0.02, 1.02)
        axis.grid(alpha=0.3)
    by_frames.legend(fontsize=7, loc="best")
    return _save(figure, path, f"{title}: mean over seeds, 95% bootstrap band")


def _learning_curves_by_algo(plt, groups: list[RowGroup], title: str, path: str,
                             targets: tuple, episodes: str) -> str:
    """Success rate against frames, one panel per learner (four to a row), one line per learned
    row of that learner with its 95% bootstrap band."""
    by_algo: dict = {}
    for group in groups:
        if group.kind == "learned" and _aligned_curves(group) is not None:
            by_algo.setdefault(group.finals[0]["algo"], []).append(group)
    columns = min(4, max(len(by_algo), 1))
    rows = -(-len(by_algo) // columns)
    # wide enough for the title over two panels
    figure, axes = plt.subplots(rows, columns, figsize=(max(3.4 * columns, 9), 3.2 * rows),
                                squeeze=False, sharey=True)
    colours = plt.get_cmap("tab10")
    for axis, (algo, members) in zip(axes.flat, by_algo.items()):
        for k, group in enumerate(members):
            frames, _, success = _aligned_curves(group)
            mean, low, high = mean_band(success)
            label = group.label.removeprefix(algo + " ").strip() or algo
            axis.plot(frames, mean, marker="o", markersize=3, color=colours(k % 10),
                      label=f"{label} ({_seeds(success.shape[0])})")
            axis.fill_between(frames, low, high, color=colours(k % 10), alpha=0.15,
                              linewidth=0)
        _draw_targets(axis, targets)
        axis.set_title(algo, fontsize=10)
        axis.set_ylim(-0.02, 1.02)
        axis.set_xlabel("environment frames", fontsize=8)
        axis.tick_params(labelsize=7)
        axis.grid(alpha=0.3)
        axis.legend(fontsize=6, loc="lower right")
    for axis in axes[:, 0]:
        axis.set_ylabel(f"{episodes} success rate")
    for axis in list(axes.flat)[len(by_algo):]:
        axis.axis("off")
    return _save(figure, path, f"{title}: mean over seeds, 95% bootstrap band", title_size=11)


def table_chart(groups: list[RowGroup], table: Table, title: str, path: str,
                targets: tuple = CONVERGED_LINE) -> str:
    """Success rate of every table row with its 95% interval; baselines in grey; a dotted line
    per target."""
    plt = _pyplot()
    labels = [s[0] for s in table.success]
    rates = np.array([s[1] for s in table.success])
    errors = np.array([[max(s[1] - s[2], 0) for s in table.success],
                       [max(s[3] - s[1], 0) for s in table.success]])
    colours = ["0.6" if s[4] else "tab:blue" for s in table.success]
    height = 0.35 * len(labels) + 1.7  # inches
    figure, axis = plt.subplots(figsize=(7.5, height))
    positions = np.arange(len(labels))[::-1]
    axis.barh(positions, rates, xerr=errors, color=colours, capsize=3)
    for position, rate, high in zip(positions, rates, errors[1] + rates):
        axis.text(high + 0.01, position, f"{rate:.2f}", va="center", fontsize=7)
    axis.set_yticks(positions, labels, fontsize=8)
    axis.set_ylim(-0.6, len(labels) - 0.4)  # no margin that grows with the number of bars
    axis.set_xlim(0, 1.08)  # room for the label right of a bar whose interval ends at 1
    axis.set_xlabel(f"{table.episodes} success rate\n(learned: IQM over seeds, bootstrap 95% CI; "
                    f"grey: baselines, rate over episodes, Wilson 95% CI)", fontsize=9)
    _draw_targets(axis, targets, vertical=True)
    # under the x label (inside, it would cover a bar's value), a fixed 0.35 inch strip
    figure.legend(*axis.get_legend_handles_labels(), fontsize=7, loc="lower center",
                  ncol=len(targets))
    axis.grid(axis="x", alpha=0.3)
    axis.set_title(title, fontsize=10)
    return _save(figure, path, rect=(0, 0.35 / height, 1, 1))


@dataclass(frozen=True)
class Line:
    """One line of a `lines_against` figure: a series' learned rows in increasing x.

    Attributes:
        x: shape (points,), the rows' values of the x column.
        success: shape (points, 3), final held-out success (IQM over seeds, low, high).
        frames_to: shape (points,), median frames to `CONVERGED_SUCCESS` over the seeds that
            reached it; NaN where none did.
        reached: shape (points,), how many seeds reached it.
        seeds: shape (points,), how many seeds were run.
        budget: shape (points,), the frames the rows' runs trained (the most of a row's).
    """

    x: np.ndarray
    success: np.ndarray
    frames_to: np.ndarray
    reached: np.ndarray
    seeds: np.ndarray
    budget: np.ndarray


def lines(groups: list[RowGroup], x_column: str, series_column: str) -> dict[str, Line]:
    """Line name -> `Line`: the learned rows that have both columns, one line per value of
    `series_column` and learner, named "value (algo)"; split by learner too because two
    learners of one scheme at one x (the paper profiles) would otherwise make one zigzag."""
    members: dict = {}
    for group in groups:
        if group.kind == "learned" and {x_column, series_column} <= set(group.columns):
            name = f"{group.columns[series_column]} ({group.finals[0]['algo']})"
            members.setdefault(name, []).append((float(group.columns[x_column]), group))
    result = {}
    for name, points in members.items():
        points.sort(key=lambda point: point[0])
        converged = [np.array(g.converged("frames"), dtype=float) for _, g in points]
        result[name] = Line(x=np.array([x for x, _ in points]),
                            success=np.array([g.success() for _, g in points]),
                            frames_to=np.array([median(c) for c in converged]),
                            reached=np.array([int(np.isfinite(c).sum()) for c in converged]),
                            seeds=np.array([c.size for c in converged]),
                            budget=np.array([max(r["frames"] for r in g.finals)
                                             for _, g in points], dtype=float))
    return result


def _draw_budget(axis, found: dict[str, Line], label: bool) -> float:
    """The training budget on a frames-to-80% panel: a level where every row trained the same
    frames, else a dotted step over x (the joints study trains its largest arms longer);
    returns the largest budget."""
    budgets: dict[float, float] = {}  # x -> the most frames a row there trained
    for line in found.values():
        for x, budget in zip(line.x, line.budget):
            budgets[x] = max(budget, budgets.get(x, 0.0))
    xs = sorted(budgets)
    top = max(budgets.values(), default=0.0)
    style = dict(color="grey", linestyle=":", linewidth=1)
    if len(set(budgets.values())) > 1:
        axis.plot(xs, [budgets[x] for x in xs], drawstyle="steps-mid", **style)
    else:
        axis.axhline(top, **style)
    if label:
        axis.text(0.01, budgets[xs[0]] if xs else top, "training budget",
                  transform=axis.get_yaxis_transform(), fontsize=7, color="grey", va="top")
    return top


def _scripted(groups: list[RowGroup]) -> list[RowGroup]:
    """The scripted baseline's rows, one per distinct env config of the study."""
    return [g for g in groups if g.kind == "baseline" and g.label == SCRIPTED]


def _draw_scripted(axis, groups: list[RowGroup], x_column: str) -> None:
    """The scripted baseline's success rate on `axis`: a dashed grey line over x where the
    study measured it at several x values (one set of baselines per value), else a level."""
    scripted = _scripted(groups)
    style = dict(color="0.45", linestyle="--", linewidth=1.2, label=f"{SCRIPTED} baseline")
    at = sorted((float(g.columns[x_column]), g.success()[0]) for g in scripted
                if x_column in g.columns)
    if len(at) > 1:
        axis.plot(*zip(*at), marker="s", markersize=3, **style)
    elif scripted:
        axis.axhline(scripted[0].success()[0], **style)


def lines_against(x_column: str, series_column: str, x_label: str, log_x: bool = False):
    """A `draw(groups, table, title, path)` of two panels against the numeric column
    `x_column`, one line per value of `series_column` (and learner): (a) final success,
    IQM over seeds with its 95% band, and the scripted baseline; (b) frames to
    `CONVERGED_SUCCESS`, median over the seeds that reached it, each point marked with how
    many did, and a cross above the training budget where none did."""
    def draw(groups: list[RowGroup], table: Table, title: str, path: str) -> str:
        plt = _pyplot()
        figure, (by_success, by_frames) = plt.subplots(1, 2, figsize=(11, 4.4), sharex=True)
        found = lines(groups, x_column, series_column)
        colours = plt.get_cmap("tab10")
        for k, (name, line) in enumerate(found.items()):
            colour = colours(k % 10)
            by_success.plot(line.x, line.success[:, 0], marker="o", color=colour, label=name)
            by_success.fill_between(line.x, line.success[:, 1], line.success[:, 2],
                                    color=colour, alpha=0.18, linewidth=0)
            _draw_frames(by_frames, line, colour, 1.05 + 0.05 * k)
        _draw_scripted(by_success, groups, x_column)
        _draw_targets(by_success, CONVERGED_LINE)
        by_success.set_ylim(-0.02, 1.02)
        by_success.set_ylabel(f"final {table.episodes} success rate")
        by_success.set_title("(a) success: IQM over seeds, 95% band", fontsize=9)
        by_success.legend(fontsize=7, loc="best")
        budget = _draw_budget(by_frames, found, label=True)
        by_frames.set_ylim(0, budget * (1.1 + 0.05 * len(found)))
        by_frames.set_ylabel(f"frames to {CONVERGED_SUCCESS:.0%} success")
        by_frames.set_title(f"(b) frames to {CONVERGED_SUCCESS:.0%}: median over the seeds that "
                            f"did (seeds that did / run);\n× above the budget: no seed did",
                            fontsize=9)
        xs = sorted({x for line in found.values() for x in line.x})
        for axis in (by_success, by_frames):
            if log_x:
                axis.set_xscale("log")
                axis.minorticks_off()  # the ticks are the measured values, labelled below
            axis.set_xticks(xs, [f"{x:g}" for x in xs])
            axis.set_xlabel(x_label)
            axis.grid(alpha=0.3)
        return _save(figure, path, title)
    return draw


def panels_against(x_column: str, series_column: str, facet_column: str, x_label: str,
                   log_x: bool = False, marked=None):
    """A `draw(groups, table, title, path)` of one panel pair per value of `facet_column` (the
    sweep: one per algorithm, in table order), four to a row: above, final success
    against the numeric `x_column`, one line per value of `series_column` with its 95% band,
    the scripted baseline and the 80% line; below, frames to `CONVERGED_SUCCESS` as in
    `lines_against` (b). `marked(groups)`, if given, maps a facet value to the (x, series
    value) starred in its panel (the sweep: each algorithm's pick)."""
    def draw(groups: list[RowGroup], table: Table, title: str, path: str) -> str:
        plt = _pyplot()
        facets = list(dict.fromkeys(g.columns[facet_column] for g in groups
                                    if g.kind == "learned" and facet_column in g.columns))
        columns = min(4, max(len(facets), 1))
        rows = -(-(len(facets) + 1) // columns)  # one slot more: the shared legend
        figure, axes = plt.subplots(
            2 * rows, columns, figsize=(3.3 * columns, 3.6 * rows), squeeze=False,
            gridspec_kw={"height_ratios": [2.2, 1] * rows})
        stars = marked(groups) if marked else {}
        colours = plt.get_cmap("tab10")
        floor = _success_floor(lines(groups, x_column, series_column).values())
        for k, facet in enumerate(facets):
            above, below = axes[2 * (k // columns), k % columns], \
                axes[2 * (k // columns) + 1, k % columns]
            members = [g for g in groups if g.kind == "baseline"
                       or g.columns.get(facet_column) == facet]
            found = lines(members, x_column, series_column)
            handles = []  # the panel's own lines; the shared key names the rest
            for j, (name, line) in enumerate(found.items()):
                series = name.rsplit(" (", 1)[0]
                handles += above.plot(line.x, line.success[:, 0], marker="o", markersize=4,
                                      color=colours(j), label=series)
                above.fill_between(line.x, line.success[:, 1], line.success[:, 2],
                                   color=colours(j), alpha=0.18, linewidth=0)
                _draw_frames(below, line, colours(j), 1.05 + 0.1 * j)
                if stars.get(facet, (None, None))[1] == series and stars[facet][0] in line.x:
                    x = stars[facet][0]
                    y = line.success[list(line.x).index(x), 0]
                    above.plot(x, y, marker="*", markersize=15, color=colours(j),
                               markeredgecolor="black", linestyle="none")
            _draw_scripted(above, groups, x_column)
            _draw_targets(above, CONVERGED_LINE)
            above.set_ylim(floor, 1.02)
            above.set_title(str(facet), fontsize=10)
            above.legend(handles=handles, fontsize=7, loc="lower right")
            budget = _draw_budget(below, found, label=False)
            below.set_ylim(0, budget * (1.1 + 0.1 * len(found)))  # room for the crosses
            below.set_xlabel(x_label, fontsize=8)
            if k % columns == 0:
                above.set_ylabel(f"final {table.episodes} success")
                below.set_ylabel(f"frames to {CONVERGED_SUCCESS:.0%}")
            xs = sorted({x for line in found.values() for x in line.x})
            for axis in (above, below):
                if log_x:
                    axis.set_xscale("log")
                    axis.minorticks_off()  # the ticks are the measured values
                axis.set_xticks(xs, [f"{x:g}" for x in xs], fontsize=7)
                axis.tick_params(axis="y", labelsize=7)
                axis.grid(alpha=0.3)
        for k in range(len(facets), rows * columns):  # the spare slots: one holds the key
            for axis in (axes[2 * (k // columns), k % columns],
                         axes[2 * (k // columns) + 1, k % columns]):
                axis.axis("off")
        key = axes[2 * (len(facets) // columns), len(facets) % columns]
        handles = [plt.Line2D([], [], color="0.45", linestyle="--", label=f"{SCRIPTED} baseline"),
                   plt.Line2D([], [], color="grey", linestyle=":",
                              label=f"{CONVERGED_SUCCESS:.0%} (above) / training budget "
                                    "(below)"),
                   plt.Line2D([], [], color="0.3", marker="x", linestyle="none",
                              label="no seed reached 80%")]
        if marked:
            handles.append(plt.Line2D([], [], color="0.3", marker="*", markersize=12,
                                      markeredgecolor="black", linestyle="none",
                                      label="the pick"))
        key.legend(handles=handles, loc="center", fontsize=8,
                   title="bands: 95% interval (IQM over seeds)\nbelow: median frames to 80%\n"
                         "over the seeds that did (did/run)", title_fontsize=8)
        return _save(figure, path, title)
    return draw


def _success_floor(found) -> float:
    """The lower end of a success axis shared by panels of `found` lines: a tenth below their
    lowest interval, never above 0.7 (the 80% line stays in view) nor below -0.02, so that
    points within a few hundredths of each other near 1.0 are told apart."""
    lowest = min((float(np.nanmin(line.success[:, 1])) for line in found), default=0.0)
    return max(-0.02, min(0.7, np.floor(10 * lowest) / 10 - 0.1))


def _draw_frames(axis, line: Line, colour, above: float) -> None:
    """Panel (b) of `lines_against` for one line: the medians, each labelled "reached/seeds",
    and a cross at `above` times that x's budget for each x at which no seed converged."""
    axis.plot(line.x, line.frames_to, marker="o", color=colour)
    for x, frames, reached, seeds, budget in zip(line.x, line.frames_to, line.reached,
                                                 line.seeds, line.budget):
        if np.isnan(frames):
            axis.plot(x, above * budget, marker="x", color=colour, linestyle="none")
        else:
            axis.annotate(f"{reached}/{seeds}", (x, frames), textcoords="offset points",
                          xytext=(4, 4), fontsize=7, color=colour)


def improvement_chart(groups: list[RowGroup], table: Table, title: str, path: str) -> str:
    """Left: each learned row's final success, IQM over seeds with its 95% interval, beside the
    scripted baseline. Right: P(row > column) for every pair of learned rows, with its 95%
    interval; bold where the interval excludes 0.5 (a verdict would call the pair separable)."""
    plt = _pyplot()
    learned = [g for g in groups if g.kind == "learned"]
    labels = [g.label for g in learned]
    points, low, high = improvement_matrix([g.values("success_rate") for g in learned])
    size = len(learned)
    figure, (intervals, matrix) = plt.subplots(
        1, 2, figsize=(5 + 1.4 * size, 1.8 + 0.55 * size),
        gridspec_kw={"width_ratios": [1, 1.6]})
    _draw_intervals(intervals, learned, _scripted(groups), plt.get_cmap("tab10"), table.episodes)
    # auto aspect: cells wider than tall, room for "0.64 [0.20, 0.96]" on two lines
    image = matrix.imshow(points, cmap="RdBu", vmin=0, vmax=1, aspect="auto")
    for i in range(size):
        for j in range(size):
            if i == j:
                continue
            separable = low[i, j] > 0.5 or high[i, j] < 0.5
            dark = abs(points[i, j] - 0.5) > 0.3  # white text where the colour is deep
            matrix.text(j, i, f"{points[i, j]:.2f}\n[{low[i, j]:.2f}, {high[i, j]:.2f}]",
                        ha="center", va="center", fontsize=6.5,
                        fontweight="bold" if separable else "normal",
                        color="white" if dark else "black")
    matrix.set_xticks(range(size), labels, fontsize=8, rotation=30, ha="right")
    matrix.set_yticks(range(size), labels, fontsize=8)
    matrix.set_xlabel("Y (column)")
    matrix.set_ylabel("X (row)")
    matrix.set_title("P(X > Y) on final success, 95% interval\n(bold: interval excludes 0.5)",
                     fontsize=9)
    figure.colorbar(image, ax=matrix, fraction=0.046, pad=0.04)
    return _save(figure, path, title)


def _draw_intervals(axis, learned: list[RowGroup], scripted: list[RowGroup], colours,
                    episodes: str) -> None:
    """rliable-style interval plot on `axis`: one bar per learned row spanning its 95%
    interval, a tick at its IQM, top to bottom in table order; the first scripted baseline
    row's rate dashed."""
    positions = np.arange(len(learned))[::-1]
    for k, (position, group) in enumerate(zip(positions, learned)):
        rate, low, high = group.success()
        axis.barh(position, high - low, left=low, height=0.6, color=colours(k % 10), alpha=0.45)
        axis.plot([rate, rate], [position - 0.3, position + 0.3], color="black", linewidth=1.5)
        axis.text(high + 0.015, position, f"{rate:.2f}", va="center", fontsize=7)
    if scripted:
        axis.axvline(scripted[0].success()[0], color="0.45", linestyle="--", linewidth=1.2,
                     label=f"{SCRIPTED} baseline")
        axis.legend(fontsize=7, loc="lower left")
    axis.set_yticks(positions, [g.label for g in learned], fontsize=8)
    axis.set_xlim(0, 1.1)  # room for the value right of an interval that ends at 1
    axis.set_xlabel(f"final {episodes} success (IQM over seeds, 95% interval)")
    axis.grid(axis="x", alpha=0.3)
