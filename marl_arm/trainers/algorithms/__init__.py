"""The algorithms, one module each, and their registry.

| name | module | face | family |
|---|---|---|---|
| `dqn` | `dqn.py` | single, `Discrete(n**m)` | Q-learning |
| `ppo` | `ppo.py` | vector, `MultiDiscrete([n]*m)` or `Box` | PPO |
| `iql` | `iql.py` | joint-as-agent | Q-learning |
| `vdn` | `vdn.py` | joint-as-agent, summed values | Q-learning |
| `qmix` | `qmix.py` | joint-as-agent, mixer on `state()` | Q-learning |
| `ippo` | `ippo.py` | joint-as-agent | PPO |
| `mappo` | `mappo.py` | joint-as-agent, critic on `state()` | PPO |

Adding an algorithm: a module with its `AlgorithmConfig` and `Algorithm` subclasses (see
`base.py`), imported here and entered in `ALGORITHMS`; or, from outside the package,
`register_algorithm(MyAlgorithm)`.
"""
from __future__ import annotations

from marl_arm.trainers.algorithms.base import FACES, Algorithm, AlgorithmConfig
from marl_arm.trainers.algorithms.dqn import DQN
from marl_arm.trainers.algorithms.ippo import IPPO
from marl_arm.trainers.algorithms.iql import IQL
from marl_arm.trainers.algorithms.mappo import MAPPO
from marl_arm.trainers.algorithms.ppo import PPO
from marl_arm.trainers.algorithms.qmix import QMIX
from marl_arm.trainers.algorithms.vdn import VDN

ALGORITHMS: dict[str, type[Algorithm]] = {
    "dqn": DQN,
    "ppo": PPO,
    "iql": IQL,
    "vdn": VDN,
    "qmix": QMIX,
    "ippo": IPPO,
    "mappo": MAPPO,
}


def get_algorithm(name: str) -> type[Algorithm]:
    """The algorithm called `name`; a `ValueError` naming the choices otherwise."""
    if name not in ALGORITHMS:
        raise ValueError(f"algo must be one of {tuple(ALGORITHMS)}, got {name!r}")
    return ALGORITHMS[name]


def register_algorithm(algorithm: type[Algorithm]) -> type[Algorithm]:
    """Enter `algorithm` under its `name` (refusing a taken name or an unknown face)."""
    if algorithm.name in ALGORITHMS and ALGORITHMS[algorithm.name] is not algorithm:
        raise ValueError(f"an algorithm called {algorithm.name!r} is already registered")
    if algorithm.face not in FACES:
        raise ValueError(f"{algorithm.name}: face must be one of {FACES}, got "
                         f"{algorithm.face!r}")
    ALGORITHMS[algorithm.name] = algorithm
    return algorithm


__all__ = ["ALGORITHMS", "Algorithm", "AlgorithmConfig", "get_algorithm", "register_algorithm"]
