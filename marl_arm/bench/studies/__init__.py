"""The studies, one declaration each (`bench.study.Study`), and their registry.

| study | rows | paper |
|---|---|---|
| `depth` | dqn on pixels with ResNet-18/34/50 | Table 1 |
| `action-space` | dqn (single), ppo (vectorized), iql, vdn, qmix, ippo, mappo | Table 2 |
| `replay` | dqn, replay on (1 or 2 collectors, or 2 sampling threads) or off | Table 3 |
| `joints` | dqn and vdn for m = 2..7 joints (plus ppo and mappo under `paper`) | beyond the paper |
| `sweep` | every action-space algorithm on one grid (lr x a knob); picks for the rest | tuning |
| `pixels` | every action-space algorithm on pixels with the small CNN | beyond the paper |
| `pixel-recipe` | dqn on the image; hidden head, proprioception, tray camera, shift | ablation |
| `headline` | the state and pixel learners on cube and training objects, 3 test sets | headline |

Adding a study: one module here defining `STUDY`, and one line in `STUDIES` below.
"""
from __future__ import annotations

from marl_arm.bench.studies import (
    action_space,
    depth,
    headline,
    joints,
    pixel_recipe,
    pixels,
    replay,
    sweep,
)
from marl_arm.bench.study import PROFILES, Study, check_profile

# In `bench all`'s order: the sweep first, since the tuned studies train with its picks.
STUDIES: dict[str, Study] = {study.name: study for study in (
    sweep.STUDY,
    depth.STUDY,
    action_space.STUDY,
    replay.STUDY,
    joints.STUDY,
    pixels.STUDY,
    pixel_recipe.STUDY,
    headline.STUDY,
)}


def get_study(name: str, all_too: bool = False) -> Study:
    """The study called `name`; a `ValueError` naming the choices otherwise (with 'all' among
    them where the caller, `all_too`, also takes every study)."""
    if name not in STUDIES:
        also = " or 'all'" if all_too else ""
        raise ValueError(f"study must be one of {tuple(STUDIES)}{also}, got {name!r}")
    return STUDIES[name]


__all__ = ["PROFILES", "STUDIES", "Study", "check_profile", "get_study"]
