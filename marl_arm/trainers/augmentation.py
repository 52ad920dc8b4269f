"""Random-shift augmentation of image observations, as in DrQ (Kostrikov et al., 2020).

Each image is padded by `pad` pixels on every side, repeating its border pixels, and cropped
back to its own size at an integer offset drawn per sample from `[0, 2 * pad]` in each
direction; offset `(pad, pad)` gives the image back unchanged. Padding and cropping are done in
one gather: output pixel `(i, j)` of a sample with offset `(dy, dx)` is input pixel
`(clamp(i + dy - pad, 0, H - 1), clamp(j + dx - pad, 0, W - 1))`, which is what the
replicate-padded image holds at `(i + dy, j + dx)`. Pixels are copied, never interpolated, so
uint8 stays uint8.

Offsets come from torch's global generator unless one is passed: a training run's checkpoints
save and restore that generator's state, so a resumed run draws the same shifts as an
uninterrupted one.
"""
from __future__ import annotations

import torch
from tensordict import TensorDictBase

# The help line of the `augment_pad` option that the Q-learning and PPO configs declare.
AUGMENT_PAD_HELP = ("random shift of every sampled minibatch's images (observation and next "
                    "observation apart), up to this many pixels (0: off; DrQ uses 4)")


def random_shift(images: torch.Tensor, pad: int, independent_dims: int | None = None,
                 generator: torch.Generator | None = None) -> torch.Tensor:
    """Shift every image by its own random offset within `pad` pixels.

    Args:
        images: (..., H, W, C), any dtype (the env's uint8 images stay uint8).
        pad: the largest shift, pixels; 0 returns `images` itself.
        independent_dims: how many leading dimensions draw offsets of their own; the images
            along the remaining leading dimensions share their sample's offset (for the joint
            face's `[batch, agents, H, W, C]`, 1 shifts the agents' copies of one camera image
            alike). None: every leading dimension draws its own.
        generator: where the offsets come from (torch's global generator if None).

    Returns:
        (..., H, W, C), the shifted images, dtype and device of `images`.
    """
    _check_pad(pad)
    if images.dim() < 3:
        raise ValueError(f"images must be (..., H, W, C), got shape {tuple(images.shape)}")
    if pad == 0:
        return images
    leading = images.shape[:-3]
    if independent_dims is None:
        independent_dims = len(leading)
    if not 0 <= independent_dims <= len(leading):
        raise ValueError(f"independent_dims must be in [0, {len(leading)}] for images of shape "
                         f"{tuple(images.shape)}, got {independent_dims}")
    drawn = leading[:independent_dims]
    offsets = torch.randint(0, 2 * pad + 1, (*drawn, 2), generator=generator)
    # The shared dimensions repeat their sample's offset.
    offsets = offsets.reshape(*drawn, *[1] * (len(leading) - independent_dims), 2)
    return shift(images, offsets.expand(*leading, 2).to(images.device), pad)


def shift(images: torch.Tensor, offsets: torch.Tensor, pad: int) -> torch.Tensor:
    """Crop each replicate-padded image at its offset (the module's docstring).

    Args:
        images: (..., H, W, C).
        offsets: (..., 2) integers, (row, column) in [0, 2 * pad]; (pad, pad) is no shift.
        pad: the padding, pixels.

    Returns:
        (..., H, W, C): pixel (i, j) of an image is pixel (i + row, j + column) of that image
        padded by `pad` pixels that repeat its border.
    """
    _check_pad(pad)
    height, width, channels = images.shape[-3:]
    if offsets.shape != (*images.shape[:-3], 2):
        raise ValueError(f"offsets must have shape {(*images.shape[:-3], 2)}, got "
                         f"{tuple(offsets.shape)}")
    if offsets.numel() and (offsets.min() < 0 or offsets.max() > 2 * pad):
        raise ValueError(f"offsets must be in [0, {2 * pad}] for pad {pad}")
    flat = images.reshape(-1, height, width, channels)
    offsets = offsets.reshape(-1, 2).long() - pad
    rows = (torch.arange(height, device=images.device) + offsets[:, :1]).clamp(0, height - 1)
    cols = (torch.arange(width, device=images.device) + offsets[:, 1:]).clamp(0, width - 1)
    sample = torch.arange(flat.shape[0], device=images.device)[:, None, None]
    return flat[sample, rows[:, :, None], cols[:, None, :]].reshape(images.shape)


def _check_pad(pad) -> None:
    if isinstance(pad, bool) or not isinstance(pad, int) or pad < 0:
        raise ValueError(f"pad must be an integer >= 0, got {pad!r}")


def shift_observations(minibatch: TensorDictBase, observation_key, pad: int,
                       shared_image: bool = False) -> TensorDictBase:
    """`minibatch` with its observation and next observation randomly shifted, each by offsets
    of its own (`random_shift`); the entries are replaced, so the storage the minibatch was
    sampled from keeps the unshifted images.

    Args:
        minibatch: a flat minibatch, batch size [B], holding `observation_key` and
            `("next", observation_key)`, images (B, [m,] H, W, C).
        observation_key: the observation's key (nested for the joint face).
        pad: the largest shift, pixels; 0 leaves the minibatch unchanged.
        shared_image: the observation is one camera image per agent (B, m, H, W, C) that every
            agent sees alike; each sample's copies then get the same shift.

    Returns:
        `minibatch` itself, changed in place.
    """
    if pad == 0:
        return minibatch
    independent_dims = minibatch.batch_dims if shared_image else None
    for key in (observation_key, ("next", *_as_tuple(observation_key))):
        minibatch.set(key, random_shift(minibatch.get(key), pad, independent_dims))
    return minibatch


def _as_tuple(key) -> tuple:
    return key if isinstance(key, tuple) else (key,)
