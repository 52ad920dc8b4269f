"""The studies, declared as data: which runs, which seeds, which budget under each profile.

A study is a list of `RunSpec` rows (a label, the table columns that describe it, and the
`TrainConfig` fields it trains with) plus the env configurations its baseline rows are measured
on. Under a profile each row is trained once per seed with that profile's `Budget`.

| study | rows | paper |
|---|---|---|
| `depth` | dqn on pixels with ResNet-18/34/50 | Table 1 |
| `action-space` | dqn (single), ppo (vectorized), iql, vdn, qmix, ippo, mappo (joint-as-agent) | Table 2 |
| `replay` | dqn with replay on (1 or 2 collector processes, or 2 sampling threads) or off | Table 3 |
| `joints` | dqn and vdn for m = 2..7 joints (plus ppo and mappo under `paper`) | beyond the paper |
| `sweep` | every action-space algorithm at each learning rate of `SWEEP_LRS` | the fair fight |
| `pixels` | every action-space algorithm on pixels with the small CNN | beyond the paper |
"""
from __future__ import annotations

from dataclasses import dataclass, field, replace

PROFILES = ("smoke", "quick", "paper")
NUM_ACTIONS = 3  # actions_per_joint in every study: the paper's three choices per joint


@dataclass(frozen=True)
class Budget:
    """What each run of a study gets under one profile.

    Attributes:
        seeds: default number of training seeds per row (`--seeds` overrides it).
        final_episodes: episodes of the final held-out evaluation of each run.
        baseline_episodes: episodes of each baseline row.
        train: `TrainConfig` fields every run of the profile shares (frames, eval cadence...).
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
        train: the `TrainConfig` fields of the row, on top of the profile's.
        paper: the paper's figures for this row, shown beside ours.
    """

    label: str
    columns: dict
    train: dict
    paper: dict = field(default_factory=dict)


@dataclass(frozen=True)
class Study:
    """A study: its rows and baselines under each profile, and what its table reports."""

    name: str
    title: str
    budgets: dict
    rows: object          # callable: profile -> list[RunSpec]
    baseline_envs: object  # callable: profile -> list[(columns, env kwargs)]

    def budget(self, profile: str) -> Budget:
        return self.budgets[profile]


_SMOKE = dict(frames=200, frames_per_batch=100, eval_every=200, eval_episodes=2, batch_size=16,
              updates_per_batch=1, ppo_epochs=1, max_cycles=10, buffer_size=1000)
_STATE = dict(obs_type="state", model="mlp", object_set="cube")


def _state_budgets(quick_frames: int, paper_frames: int) -> dict:
    return {
        "smoke": Budget(seeds=1, final_episodes=3, baseline_episodes=3, train=dict(_SMOKE)),
        "quick": Budget(seeds=5, final_episodes=100, baseline_episodes=100,
                        train=dict(frames=quick_frames, eval_every=quick_frames // 4,
                                   eval_episodes=20)),
        "paper": Budget(seeds=10, final_episodes=200, baseline_episodes=200,
                        train=dict(frames=paper_frames, eval_every=paper_frames // 20,
                                   eval_episodes=50)),
    }


# -- depth (paper Table 1) ---------------------------------------------------------------------
_PAPER_DEPTH = {18: {"memory": "34.8m", "steps": 59, "policy_s": 0.82, "task_s": 48.48},
                34: {"memory": "67.2m", "steps": 46, "policy_s": 1.13, "task_s": 51.98},
                50: {"memory": "112m (52 layers)", "steps": 41, "policy_s": 1.35,
                     "task_s": 55.35}}


def _depth_rows(profile: str) -> list[RunSpec]:
    return [RunSpec(f"resnet{layers}", {"layers": layers},
                    dict(algo="dqn", obs_type="pixels", model=f"resnet{layers}",
                         object_set="cube"), _PAPER_DEPTH[layers])
            for layers in (18, 34, 50)]


_DEPTH_BUDGETS = {
    "smoke": Budget(seeds=1, final_episodes=2, baseline_episodes=3,
                    train={**_SMOKE, "image_size": 16, "batch_size": 4, "eval_episodes": 1}),
    "quick": Budget(seeds=5, final_episodes=10, baseline_episodes=100,
                    train=dict(frames=1000, frames_per_batch=200, eval_every=500,
                               eval_episodes=5, batch_size=16, updates_per_batch=2,
                               buffer_size=1000)),
    "paper": Budget(seeds=5, final_episodes=100, baseline_episodes=200,
                    train=dict(frames=200_000, eval_every=20_000, eval_episodes=20,
                               buffer_size=50_000)),
}

# -- action space (paper Table 2) --------------------------------------------------------------
_SCHEMES = {"dqn": "single", "ppo": "vectorized", "iql": "joint-as-agent",
            "vdn": "joint-as-agent", "qmix": "joint-as-agent", "ippo": "joint-as-agent",
            "mappo": "joint-as-agent"}
_PAPER_ACTION_SPACE = {"dqn": {"steps": 46, "training_h": 7.5},
                       "ppo": {"steps": 73, "training_h": 13.5}}


def action_space_name(scheme: str, num_joints: int) -> str:
    """The action space a scheme gives the learner, e.g. `Discrete(27)` for single, 3 joints."""
    if scheme == "single":
        return f"Discrete({NUM_ACTIONS ** num_joints})"
    if scheme == "vectorized":
        return f"MultiDiscrete([{NUM_ACTIONS}]*{num_joints})"
    return f"{num_joints} x Discrete({NUM_ACTIONS})"


def _action_space_rows(profile: str) -> list[RunSpec]:
    return [RunSpec(algo, {"scheme": scheme, "action_space": action_space_name(scheme, 3)},
                    dict(algo=algo, **_STATE), _PAPER_ACTION_SPACE.get(algo, {}))
            for algo, scheme in _SCHEMES.items()]


# -- replay (paper Table 3) --------------------------------------------------------------------
_REPLAY_ROWS = [
    ("replay, 1 process", {"replay": True, "collectors": 1, "sampling_threads": 0},
     dict(replay=True, workers=1), {"converging_h": 7.5, "threads": 2}),
    ("replay, 2 collector processes", {"replay": True, "collectors": 2, "sampling_threads": 0},
     dict(replay=True, workers=2), {}),
    ("replay, 2 sampling threads", {"replay": True, "collectors": 1, "sampling_threads": 2},
     dict(replay=True, prefetch=2), {}),
    ("no replay", {"replay": False, "collectors": 1, "sampling_threads": 0},
     dict(replay=False), {"converging_h": 17, "threads": 1}),
]


def _replay_rows(profile: str) -> list[RunSpec]:
    return [RunSpec(label, columns, dict(algo="dqn", **_STATE, **train), paper)
            for label, columns, train, paper in _REPLAY_ROWS]


# -- joints (beyond the paper) -----------------------------------------------------------------
_JOINT_COUNTS = {"smoke": (2, 7), "quick": (2, 3, 4, 5, 6, 7), "paper": (2, 3, 4, 5, 6, 7)}
_JOINT_ALGOS = {"smoke": ("dqn", "vdn"), "quick": ("dqn", "vdn"),
                "paper": ("dqn", "ppo", "vdn", "mappo")}


def _joints_rows(profile: str) -> list[RunSpec]:
    return [RunSpec(f"{algo} m={m}", {"joints": m, "scheme": _SCHEMES[algo],
                                      "action_space": action_space_name(_SCHEMES[algo], m)},
                    dict(algo=algo, num_joints=m, **_STATE))
            for m in _JOINT_COUNTS[profile] for algo in _JOINT_ALGOS[profile]]


def _cube_baselines(profile: str) -> list[tuple[dict, dict]]:
    return [({}, {"object_set": "cube", "num_joints": 3})]


def _joints_baselines(profile: str) -> list[tuple[dict, dict]]:
    return [({"joints": m}, {"object_set": "cube", "num_joints": m})
            for m in _JOINT_COUNTS[profile]]


# -- the hyper-parameter sweep every algorithm gets ----------------------------------------------
SWEEP_LRS = (1e-4, 3e-4, 1e-3)  # Adam learning rates; 3e-4 is the default of every other study
_SWEEP_ALGOS = {"smoke": ("dqn", "vdn"), "quick": tuple(_SCHEMES), "paper": tuple(_SCHEMES)}


def _sweep_rows(profile: str) -> list[RunSpec]:
    lrs = SWEEP_LRS[::2] if profile == "smoke" else SWEEP_LRS
    return [RunSpec(f"{algo} lr={lr:g}", {"algo": algo, "scheme": _SCHEMES[algo], "lr": f"{lr:g}"},
                    dict(algo=algo, lr=lr, **_STATE))
            for algo in _SWEEP_ALGOS[profile] for lr in lrs]


def _sweep_budgets() -> dict:
    budgets = _state_budgets(15_000, 300_000)
    return {**budgets, "quick": replace(budgets["quick"], seeds=2),
            "paper": replace(budgets["paper"], seeds=3)}


# -- every algorithm on pixels -------------------------------------------------------------------
_PIXEL_ALGOS = {"smoke": ("dqn", "mappo"), "quick": tuple(_SCHEMES), "paper": tuple(_SCHEMES)}


def _pixels_rows(profile: str) -> list[RunSpec]:
    return [RunSpec(algo, {"scheme": _SCHEMES[algo], "model": "cnn"},
                    dict(algo=algo, obs_type="pixels", model="cnn", object_set="cube"))
            for algo in _PIXEL_ALGOS[profile]]


_PIXELS_BUDGETS = {
    "smoke": Budget(seeds=1, final_episodes=2, baseline_episodes=3,
                    train={**_SMOKE, "image_size": 32, "batch_size": 4, "eval_episodes": 1}),
    "quick": Budget(seeds=3, final_episodes=50, baseline_episodes=100,
                    train=dict(frames=5000, eval_every=1250, eval_episodes=10,
                               buffer_size=5000)),
    "paper": Budget(seeds=5, final_episodes=100, baseline_episodes=200,
                    train=dict(frames=200_000, eval_every=20_000, eval_episodes=20,
                               buffer_size=50_000)),
}

STUDIES = {
    "depth": Study("depth", "Network depth on pixels (paper Table 1)", _DEPTH_BUDGETS,
                   _depth_rows, _cube_baselines),
    "action-space": Study("action-space", "Action space: one agent or one per joint "
                          "(paper Table 2)", _state_budgets(15_000, 300_000),
                          _action_space_rows, _cube_baselines),
    "replay": Study("replay", "Replay and threads (paper Table 3)",
                    _state_budgets(15_000, 300_000), _replay_rows, _cube_baselines),
    "joints": Study("joints", "Scaling with the number of joints (beyond the paper)",
                    _state_budgets(6_000, 200_000), _joints_rows, _joints_baselines),
    "sweep": Study("sweep", "Learning-rate sweep: the same grid for every algorithm",
                   _sweep_budgets(), _sweep_rows, _cube_baselines),
    "pixels": Study("pixels", "Every algorithm on pixels (small CNN)", _PIXELS_BUDGETS,
                    _pixels_rows, _cube_baselines),
}


def get_study(name: str) -> Study:
    """The study called `name`; a `ValueError` naming the choices otherwise."""
    if name not in STUDIES:
        raise ValueError(f"study must be one of {tuple(STUDIES)} or 'all', got {name!r}")
    return STUDIES[name]


def check_profile(profile: str) -> None:
    if profile not in PROFILES:
        raise ValueError(f"profile must be one of {PROFILES}, got {profile!r}")
