"""n-step transitions for the Q-learners, by TorchRL's `MultiStep`, over one collected batch.

Transition t of a batch becomes `(s_t, a_t, R_t, s_{t+k}, terminated_{t+k-1})` with
`R_t = sum_{i<k} gamma**i * r_{t+i}` and `k = steps_to_next_obs`: n, or fewer where the episode
ends (at its last frame) or the batch does. A batch is cut mid-episode every `frames_per_batch`
frames; a frame whose window crosses the cut gets the k-step return of the frames the batch
holds, bootstrapped from the batch's last next observation with `gamma**k`, never a sum across
the cut. The TD target is then `R_t + gamma**k * (1 - terminated) * Q'(s_{t+k})`: TorchRL's
TD(0) estimator raises its gamma to `steps_to_next_obs` when the key is present. As in Rainbow,
the n-step returns of replayed epsilon-greedy data are not corrected for being off-policy.

Two things `MultiStep` does not do by itself, done here:
- Its `done_keys` are left at the window's first frame while the next observation moves to its
  last, so a window that ends in a termination kept `terminated = False` and would bootstrap
  from the terminal observation. Giving it no `done_keys` moves the flags with the next
  observation (a window never spans an episode end, so only its last frame can be done).
- `steps_to_next_obs` is written at the root, shape [*B, T]; the TD estimator reads it beside the
  reward it discounts, shaped as that reward. For a per-agent reward `(group, "reward")`,
  `[*B, T, m, 1]`, a copy of that shape is written as `(group, "steps_to_next_obs")`.
"""
from __future__ import annotations

from tensordict import TensorDictBase
from torchrl.data.postprocs import MultiStep

STEPS_KEY = "steps_to_next_obs"  # TorchRL's name, which its value estimators read
# What `MultiStep` adds that nothing here reads: its own discount and "nonterminal" (False at
# a batch cut, which is no termination), and the one-step reward.
_UNUSED_KEYS = ("gamma", "nonterminal", ("next", "original_reward"))


def steps_key_beside(reward_key) -> tuple:
    """Where the steps count that discounts the reward at `reward_key` is kept."""
    group = reward_key[:-1] if isinstance(reward_key, tuple) else ()
    return (*group, STEPS_KEY)


def n_step_transitions(batch: TensorDictBase, n_steps: int, gamma: float,
                       reward_key="reward") -> TensorDictBase:
    """`batch` with every transition extended to n steps (see the module's docstring).

    Args:
        batch: one collected batch, time last: [T] or [workers, T], with `("next", "done")`
            marking episode ends (shape [*B, T, 1]) and `("next", reward_key)`.
        n_steps: the largest number of rewards summed; 1 returns `batch` unchanged.
        gamma: the discount of the summed rewards (the learner's).
        reward_key: the reward to sum, e.g. `("joint", "reward")` ([*B, T, m, 1]).

    Returns:
        A new tensordict of `batch`'s shape: the n-step reward at `("next", reward_key)`,
        every other `"next"` entry (observations, state, done flags) taken from the window's last
        frame, and the window's length k (int64) at `"steps_to_next_obs"` ([*B, T]) and, for a
        reward in a group, at `(group, "steps_to_next_obs")` with the reward's shape.
    """
    if n_steps == 1:
        return batch
    multi_step = MultiStep(gamma=gamma, n_steps=n_steps)
    multi_step.reward_keys = (reward_key,)
    multi_step.done_keys = ()  # move the done flags with the next observation (docstring)
    out = multi_step(batch).exclude(*_UNUSED_KEYS)
    beside = steps_key_beside(reward_key)
    if beside != (STEPS_KEY,):
        reward = out.get(("next", reward_key))
        steps = out.get(STEPS_KEY)
        out.set(beside, steps.reshape(*steps.shape, *[1] * (reward.dim() - steps.dim()))
                .expand(reward.shape).clone())
    return out
