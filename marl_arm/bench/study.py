"""What a study declaration is: its rows, budgets, baselines, table columns, notes and plots.

Each study is one module of `marl_arm/bench/studies/` holding one `Study`; the registry in
`marl_arm/bench/studies/__init__.py` lists them. A row's `train` dict is flat: env keywords
(`ArmGraspConfig` fields) and learner fields side by side, on top of the profile's `Budget.train`.
The baseline rows are measured on the env config of the learned rows, derived from those dicts.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Callable

from marl_arm.bench.plots import learning_curves, table_chart
from marl_arm.envs.config import ArmGraspConfig

PROFILES = ("smoke", "quick", "paper", "demo")  # demo: the README's first command, one study
ENV_FIELDS = tuple(f.name for f in dataclasses.fields(ArmGraspConfig))
# The baseline controllers act on privileged state; what the learner sees changes no episode.
BASELINE_BLIND_FIELDS = ("obs_type", "image_size", "rgbd", "wrist_camera", "camera",
                         "render_mode")


@dataclass(frozen=True)
class Budget:
    """What each run of a study gets under one profile.

    Attributes:
        seeds: default number of training seeds per row (`--seeds` overrides it).
        final_episodes: episodes of the final held-out evaluation of each run.
        baseline_episodes: episodes of each baseline row.
        train: training fields every run of the profile shares (frames, eval cadence, and the
            task's env keywords such as `object_set` or `max_cycles`).
    """

    seeds: int
    final_episodes: int
    baseline_episodes: int
    train: dict


@dataclass(frozen=True)
class RunSpec:
    """One row of a study's table, trained once per seed.

    Attributes:
        label: the row's name, unique in its study (also its run directories' prefix).
        columns: the table columns that describe the row (e.g. `{"layers": 18}`).
        train: the row's training fields, on top of the profile's.
        paper: the paper's figures for this row, shown beside ours.
    """

    label: str
    columns: dict
    train: dict
    paper: dict = field(default_factory=dict)


# Every study's plots unless it names its own (a study adds to them: `(*DEFAULT_PLOTS, ...)`).
DEFAULT_PLOTS = (("learning_curves.png", learning_curves), ("success.png", table_chart))
# Evaluation episodes: held out from training (whose seeds are below 1,000,000), and a second
# set the sweep chooses on, apart from the held-out one every other study reports.
HELD_OUT_SEED = 1_000_000
VALIDATION_SEED = 2_000_000


@dataclass(frozen=True)
class Study:
    """One study, declared whole.

    Attributes:
        name: the `marl-arm bench` name, also its `results/` folder.
        title: the table's and plots' title.
        budgets: profile -> `Budget`.
        rows: profile -> the `RunSpec` rows trained under it.
        columns: (header, cell) pairs; `cell(RowGroup) -> str` (builders in `bench.tables`).
        notes: `note(groups) -> str` each, printed under the table after the common note.
        plots: (file name, `draw(groups, table, title, path)`) pairs, drawn into `plots/`.
        baseline_columns: env field -> the table column naming it in the baseline rows, for the
            env fields on which the rows differ: one set of baselines per distinct config.
        exports: (file name, `make(groups) -> dict`) pairs, written as JSON beside the table
            (the sweep's `picks.json`).
        tuned: whether its quick and paper runs on state train with the sweep's picks
            (`bench.tuning`; the sweep is on state, so pixel rows keep their own recipe).
        evaluations: (name, env keywords) pairs: every run is also evaluated, on its budget's
            final episodes, in the training env changed by each (the headline's object sets).
        eval_seed: the seed of the first episode of every evaluation of its runs and
            baselines: `HELD_OUT_SEED`, or the sweep's `VALIDATION_SEED`, so that it picks
            configurations on other episodes than those the tuned studies report.
    """

    name: str
    title: str
    budgets: dict
    rows: Callable[[str], list]
    columns: tuple
    notes: tuple = ()
    plots: tuple = DEFAULT_PLOTS
    baseline_columns: dict = field(default_factory=dict)
    exports: tuple = ()
    tuned: bool = False
    evaluations: tuple = ()
    eval_seed: int = HELD_OUT_SEED

    @property
    def episodes(self) -> str:
        """What its tables and plots call the episodes its runs are evaluated on."""
        return "held-out" if self.eval_seed == HELD_OUT_SEED else "validation"

    def budget(self, profile: str) -> Budget:
        check_profile(profile)
        if profile not in self.budgets:
            raise ValueError(f"study {self.name!r} has no {profile!r} profile; it has "
                             f"{tuple(self.budgets)}")
        return self.budgets[profile]

    def baseline_envs(self, profile: str) -> list[tuple[dict, dict]]:
        """(columns, env keywords) per distinct env config of the rows under `profile`.

        The env keywords are the `ArmGraspConfig` fields of the rows' training dicts (on top of
        the budget's), less `BASELINE_BLIND_FIELDS`; a field on which rows differ must be named
        in `baseline_columns`, otherwise a `ValueError` names it.
        """
        budget = self.budget(profile)
        envs: dict = {}
        for spec in self.rows(profile):
            env = {k: v for k, v in {**budget.train, **spec.train}.items()
                   if k in ENV_FIELDS and k not in BASELINE_BLIND_FIELDS}
            envs.setdefault(tuple(sorted(env.items())), env)
        configs = list(envs.values())
        differing = {k for env in configs for k in set(env) | set(configs[0])
                     if env.get(k) != configs[0].get(k)}
        undeclared = sorted(differing - set(self.baseline_columns))
        if undeclared:
            raise ValueError(f"study {self.name!r}: its rows differ on env fields {undeclared}; "
                             f"name a table column for each in baseline_columns")
        return [({column: env.get(name) for name, column in self.baseline_columns.items()}, env)
                for env in configs]


def check_profile(profile: str) -> None:
    if profile not in PROFILES:
        raise ValueError(f"profile must be one of {PROFILES}, got {profile!r}")
