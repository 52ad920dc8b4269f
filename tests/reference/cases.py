"""The tiny seeded training runs whose metrics `reference_runs.json` records (see `record.py`).

Each case is a flat dict of training options (env keywords and learner fields together, as the
`marl-arm train` command line takes them).
"""
from __future__ import annotations

import math

TINY = dict(frames=300, frames_per_batch=100, eval_every=200, eval_episodes=2, batch_size=32,
            updates_per_batch=2, ppo_epochs=1, max_cycles=15, object_set="cube",
            buffer_size=1000)
ALGOS = ("dqn", "ppo", "iql", "vdn", "qmix", "ippo", "mappo")


def _cases() -> dict:
    cases = {}
    for algo in ALGOS:
        cases[f"{algo}-state"] = dict(TINY, algo=algo)
        cases[f"{algo}-pixels"] = dict(TINY, algo=algo, obs_type="pixels", model="cnn",
                                       image_size=32)
    for algo in ("dqn", "ppo", "vdn"):
        cases[f"{algo}-pixels-proprio"] = dict(TINY, algo=algo, obs_type="pixels_proprio",
                                               model="cnn", image_size=32)
    for algo in ("ppo", "mappo"):
        cases[f"{algo}-continuous"] = dict(TINY, algo=algo, continuous=True)
    for name, changes in (("no-replay", dict(replay=False)),
                          ("prioritized", dict(prioritized=True)),
                          ("hard-target", dict(target_update_period=3, huber=False))):
        cases[f"dqn-{name}"] = dict(TINY, algo="dqn", **changes)
    cases["vdn-unshared"] = dict(TINY, algo="vdn", share_params=False)
    return cases


REFERENCE_CASES = _cases()


def weights_fingerprint(state_dicts: dict) -> list[float]:
    """[sum, sum of squares] over every floating-point tensor of the modules' state dicts."""
    total, squares = 0.0, 0.0
    for state in state_dicts.values():
        for tensor in state.values():
            if hasattr(tensor, "is_floating_point") and tensor.is_floating_point():
                total += float(tensor.double().sum())
                squares += float(tensor.double().pow(2).sum())
    return [total, squares]


def comparable_rows(rows: list[dict]) -> list[dict]:
    """Metrics rows without the wall-clock fields (which differ from run to run)."""
    drop = ("wall_s", "fps", "seconds_per_task", "policy_ms_per_step", "mean_episode_seconds")
    return [{k: (None if isinstance(v, float) and math.isnan(v) else v)
             for k, v in row.items() if k not in drop} for row in rows]


def tiny_config(flat: dict, out: str):
    """The `TrainConfig` of `flat`, without the options its algorithm does not have (`TINY`
    sets both families' options; before algorithms owned their options, each ignored the
    other family's)."""
    from marl_arm.trainers import TrainConfig
    from marl_arm.trainers.config import shared_options_for

    return TrainConfig.from_options(**shared_options_for(flat["algo"], flat), out=out)


def run_case(flat: dict, out: str) -> dict:
    """Train `flat` into `out`; its comparable metrics rows and final-weights fingerprint."""
    from marl_arm.trainers import Trainer
    from marl_arm.trainers.metrics import read_metrics

    trainer = Trainer(tiny_config(flat, out))
    trainer.run()
    modules = {k: m.state_dict() for k, m in trainer.agent.modules().items()}
    return {"rows": comparable_rows(read_metrics(out)), "weights": weights_fingerprint(modules)}
