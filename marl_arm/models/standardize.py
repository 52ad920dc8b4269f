"""Running standardisation of state inputs: (x - mean) / max(std, floor).

The statistics start from those of a short random rollout (`marl_arm.trainers.normalization`),
weighed as that rollout's `PRIOR_COUNT` observations, and then follow what the policy visits:
after each collected batch has been learnt from, the trainer folds its observations in
(`observing`), as Stable-Baselines3's `VecNormalize` does at every step. Fixed statistics of a
random rollout describe an arm near home, which a policy that reaches and grasps leaves behind
(measured: frozen at ours' fixed statistics, SB3's DQN fell from 0.80 to 0.62 and its PPO from
0.85 to 0.79; `docs/decisions.md`).
"""
from __future__ import annotations

import contextlib
from collections.abc import Iterator

import torch
from torch import nn

PRIOR_COUNT = 600  # the random rollout's steps (`normalization.ROLLOUT_STEPS`)
# A random rollout barely moves the joints that are not agents (std 1e-4 rad) and stays near
# home, so raw statistics turned a 0.04 rad sag of a held joint into an input of 190 standard
# deviations (measured on a DQN run that collapsed from 90% to 0% success); 5 cm, or 0.05 rad.
STD_FLOOR = 0.05
STATISTICS = ("mean", "var", "count")  # the buffers of a `Standardize`


class Standardize(nn.Module):
    """(x - mean) / max(std, floor) over x's last dimension (size D).

    The statistics are buffers, so checkpoints keep them and collector processes receive them
    with the weights. While `observing`, a forward pass folds its input into them first
    (Chan's parallel update of the mean and variance); they change in place, so the loss
    modules' functional copies of the online networks share them (the trainer copies them into
    the target networks, `trainer.share_statistics_with_targets`).
    """

    def __init__(self, mean: torch.Tensor, std: torch.Tensor, count: int = PRIOR_COUNT,
                 floor: float = STD_FLOOR):
        super().__init__()
        self.floor, self.observing = floor, False
        self.register_buffer("mean", torch.as_tensor(mean, dtype=torch.float32).clone())
        self.register_buffer("var", torch.as_tensor(std, dtype=torch.float32).square())
        self.register_buffer("count", torch.tensor(float(count)))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        if self.observing:
            self.update(x)
        return (x - self.mean) / self.var.sqrt().clamp_min(self.floor)

    @torch.no_grad()
    def update(self, x: torch.Tensor) -> None:
        """Fold the observations `x`, shape (..., D), into the statistics."""
        x = x.reshape(-1, self.mean.shape[-1]).to(self.mean.dtype)
        n = x.shape[0]
        batch_mean, batch_var = x.mean(0), x.var(0, unbiased=False)
        delta, total = batch_mean - self.mean, self.count + n
        squares = self.var * self.count + batch_var * n + delta.square() * self.count * n / total
        self.mean.add_(delta * n / total)
        self.var.copy_(squares / total)
        self.count.copy_(total)


@contextlib.contextmanager
def observing(*networks: nn.Module) -> Iterator[None]:
    """Within it, every `Standardize` of `networks` folds the inputs of its forward passes
    into its statistics (each module once, however many networks share it)."""
    modules = {id(m): m for net in networks for m in net.modules() if isinstance(m, Standardize)}
    for module in modules.values():
        module.observing = True
    try:
        yield
    finally:
        for module in modules.values():
            module.observing = False
