"""Which held-out episodes a row misses, seed by seed, and whether a reference controller
misses them too (`marl-arm misses`).

Every evaluation of a study starts at the same seed (`Study.eval_seed`), so its i-th episode is
the same object in the same pose for every run and every baseline evaluated on that object set. That
turns the per-episode outcomes of `runs.jsonl` into a diagnosis: episodes that every seed of a row
misses are hard for the recipe, not for one run; episodes that the privileged scripted controller
(which reads the object's pose) also misses are the gripper's limit, not the policy's aim; the
rest are the aim. The episodes most missed are the ones to film (`marl-arm eval RUN --filmstrip
PNG --filmstrip-seed S`).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

FINAL = "final"  # the evaluation on the run's own training set


@dataclass(frozen=True)
class MissReport:
    """The misses of one row's seeds on one evaluation, beside a reference's.

    Attributes:
        row: the row's label.
        evaluation: `FINAL` or the name of one of the study's extra evaluations.
        first_seed: the seed of the evaluation's first episode (episode i has seed first + i).
        seeds: the row's training seeds, in the order of `missed`'s rows.
        missed: whether each seed's policy missed each episode, bool, shape (seeds, episodes).
        reference: the reference's name (`describe`), or None.
        reference_missed: the reference's misses on the same episodes, bool, shape (episodes,),
            or None.
    """

    row: str
    evaluation: str
    first_seed: int
    seeds: tuple[int, ...]
    missed: np.ndarray
    reference: str | None = None
    reference_missed: np.ndarray | None = None

    @property
    def counts(self) -> np.ndarray:
        """How many seeds missed each episode, shape (episodes,)."""
        return self.missed.sum(axis=0)

    def missed_by(self) -> list[int]:
        """Episodes missed by exactly k seeds, for k = 0 .. len(seeds)."""
        return np.bincount(self.counts, minlength=len(self.seeds) + 1).tolist()

    def most_missed(self, limit: int) -> list[tuple[int, int]]:
        """Up to `limit` (episode seed, seeds that missed it) pairs, most missed first (ties in
        episode order); episodes no seed missed are left out."""
        order = sorted(np.flatnonzero(self.counts), key=lambda i: (-self.counts[i], i))
        return [(self.first_seed + int(i), int(self.counts[i])) for i in order[:limit]]


def describe(row: dict) -> str:
    """A runs.jsonl row's name: its label, and its columns where it has any
    (`scripted [trained_on=train]`), which tell apart baselines of one label."""
    columns = ", ".join(f"{key}={value}" for key, value in sorted(row["columns"].items()))
    return f"{row['label']} [{columns}]" if columns else row["label"]


def miss_report(rows: list[dict], row: str, evaluation: str = FINAL,
                reference: str | None = None, baseline_columns: dict | None = None,
                evaluation_env: dict | None = None) -> MissReport:
    """The `MissReport` of the row labelled `row` in a study's `rows` (runs.jsonl), on
    `evaluation`, beside the baseline `reference` (its label, or `describe`'s name where the
    label is ambiguous).

    `baseline_columns` (the study's: env field -> the baseline rows' column) and
    `evaluation_env` (the env keywords of `evaluation`) let a reference evaluated on another
    object set than the row's evaluation be refused; a `ValueError` names every mismatch.
    """
    finals = sorted((r for r in rows if r["kind"] == "final" and r["label"] == row),
                    key=lambda r: r["seed"])
    if not finals:
        labels = sorted({r["label"] for r in rows if r["kind"] == "final"})
        raise ValueError(f"row must be a trained row of the study, one of {labels}, "
                         f"got {row!r}")
    outcomes = [_evaluation_of(final, evaluation) for final in finals]
    first_seed, episodes = _same_episodes(outcomes, f"the seeds of {row!r}")
    missed = np.array([[not s for s in stats["episode_successes"]] for stats in outcomes],
                      dtype=bool)
    report = MissReport(row, evaluation, first_seed, tuple(r["seed"] for r in finals), missed)
    if reference is None:
        return report
    baseline = _baseline(rows, reference)
    _same_episodes([outcomes[0], baseline], f"{row!r} and the reference {reference!r}")
    _check_same_env(finals[0], baseline, baseline_columns or {}, evaluation_env)
    return MissReport(row, evaluation, first_seed, report.seeds, missed, describe(baseline),
                      np.array([not s for s in baseline["episode_successes"]], dtype=bool))


def _evaluation_of(final: dict, evaluation: str) -> dict:
    if evaluation == FINAL:
        return final
    extra = final.get("evaluations") or {}
    if evaluation not in extra:
        raise ValueError(f"evaluation must be {FINAL!r} or one of the row's evaluations "
                         f"{sorted(extra)}, got {evaluation!r}")
    return extra[evaluation]


def _same_episodes(outcomes: list[dict], what: str) -> tuple[int, int]:
    """The (first seed, episodes) that every one of `outcomes` shares; a `ValueError` if not,
    or if one recorded no per-episode outcomes."""
    if any(not stats.get("episode_successes") for stats in outcomes):
        raise ValueError(f"{what}: an evaluation recorded no per-episode outcomes "
                         f"(a run finished before runs recorded them): retrain it")
    spans = {(stats["first_seed"], stats["episodes"]) for stats in outcomes}
    if len(spans) != 1:
        raise ValueError(f"{what} were evaluated on different episodes "
                         f"(first seed, episodes): {sorted(spans)}")
    return next(iter(spans))


def _baseline(rows: list[dict], reference: str) -> dict:
    baselines = [r for r in rows if r["kind"] == "baseline"]
    matches = [r for r in baselines if describe(r) == reference] or \
        [r for r in baselines if r["label"] == reference]
    if len(matches) != 1:
        names = sorted(describe(r) for r in baselines)
        problem = "is ambiguous" if matches else "names no baseline"
        raise ValueError(f"reference {problem}: it must be one of {names}, got {reference!r}")
    return matches[0]


def _check_same_env(final: dict, baseline: dict, baseline_columns: dict,
                    evaluation_env: dict | None) -> None:
    """Refuse a reference whose env, as its columns name it, differs from the evaluation's:
    the evaluation's env keywords where it has them, else the row's own columns."""
    differ = []
    for field, column in baseline_columns.items():
        theirs = baseline["columns"].get(column)
        ours = (evaluation_env[field] if evaluation_env and field in evaluation_env
                else final["columns"].get(column))
        if theirs is not None and ours is not None and theirs != ours:
            differ.append(f"{field} {theirs!r} where the evaluation has {ours!r}")
    if differ:
        raise ValueError(f"reference {describe(baseline)!r} was evaluated on other episodes: "
                         + "; ".join(differ))


def format_report(report: MissReport, limit: int = 10) -> str:
    """The report as markdown lines: misses per seed, episodes by how many seeds missed them,
    the share of the misses the reference makes too, and the most missed episodes."""
    episodes, seeds = report.missed.shape[1], len(report.seeds)
    on = "its own training set" if report.evaluation == FINAL else report.evaluation
    lines = [f"{report.row!r} on {on}: {episodes} episodes from seed {report.first_seed}, "
             f"{seeds} seed{'' if seeds == 1 else 's'}", "",
             "| seed | misses | miss rate |" + (" also missed by the reference |"
                                               if report.reference else ""),
             "|---|---|---|" + ("---|" if report.reference else "")]
    for seed, missed in zip(report.seeds, report.missed):
        line = f"| {seed} | {int(missed.sum())} | {missed.mean():.3f} |"
        if report.reference_missed is not None:
            line += f" {int((missed & report.reference_missed).sum())} |"
        lines.append(line)
    by = report.missed_by()
    lines += ["", "episodes missed by k of the seeds: "
              + ", ".join(f"k={k}: {n}" for k, n in enumerate(by))]
    if report.reference_missed is not None:
        ref = report.reference_missed
        every = report.counts == seeds
        lines.append(f"the reference {report.reference!r} misses {int(ref.sum())} episodes; "
                     f"of the {int(every.sum())} every seed misses, it misses "
                     f"{int((every & ref).sum())}")
    most = report.most_missed(limit)
    if most:
        marks = [f"{seed} ({count}/{seeds}"
                 + (", reference too" if report.reference_missed is not None
                    and report.reference_missed[seed - report.first_seed] else "") + ")"
                 for seed, count in most]
        lines.append("most missed episodes (film one: `marl-arm eval RUN --filmstrip PNG "
                     "--filmstrip-seed S`): " + ", ".join(marks))
    return "\n".join(lines)
