"""Feature extractors: an MLP for state vectors; a small CNN, DrQ's encoder, a keypoint encoder
(spatial softmax) and ResNet-18/34/50 for images.

Images arrive as the env gives them, uint8 of shape (..., H, W, C): C = 3 (RGB), plus 1 with the
depth channel and 3 with the wrist camera's view; encoders scale them to [0, 1] and move channels
first themselves. Every encoder maps (..., *obs_shape) to (..., features).
"""
from __future__ import annotations

import torch
import torchvision
from torch import nn

from marl_arm.models.standardize import Standardize

ENCODERS = ("mlp", "cnn", "drq", "keypoints", "resnet18", "resnet34", "resnet50")
IMAGE_ENCODERS = ENCODERS[1:]
PRECISIONS = ("float32", "bfloat16")  # the arithmetic of an image encoder's body
CNN_MIN_IMAGE_SIZE = 21  # the smallest image the small CNN's 5/5/3 stride-2 convolutions fit
DRQ_FEATURES = 50  # DrQ's feature_dim
KEYPOINTS = 32  # feature maps the keypoint encoder reduces to one (x, y) point each
KEYPOINT_HIDDEN = 256


class _FlattenBatch(nn.Module):
    """Apply `body` to inputs with any number of leading batch dimensions.

    With `bfloat16`, an image body runs under bfloat16 autocast (its convolutions and linear
    layers in bfloat16, its weights and gradients float32) and returns float32 features, so
    the heads, the values and the losses stay float32.
    """

    def __init__(self, body: nn.Module, event_dims: int, features: int, image: bool,
                 bfloat16: bool = False):
        super().__init__()
        self.body, self.event_dims, self.features, self.image = body, event_dims, features, image
        self.bfloat16 = bfloat16

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        batch = x.shape[:x.dim() - self.event_dims]
        x = x.reshape(-1, *x.shape[x.dim() - self.event_dims:])
        if not self.image:
            return self.body(x).reshape(*batch, self.features)
        # (the permuted image is channels-last in memory, the layout oneDNN convolutions prefer)
        x = x.permute(0, 3, 1, 2).float().div(255.0)
        with torch.autocast(x.device.type, dtype=torch.bfloat16, enabled=self.bfloat16):
            features = self.body(x)
        return features.float().reshape(*batch, self.features)


def image_encoders(network: nn.Module) -> list[nn.Module]:
    """The image encoders inside `network` (each maps (..., H, W, C) to (..., features))."""
    return [m for m in network.modules() if isinstance(m, _FlattenBatch) and m.image]


def _mlp(in_features: int, hidden: int, input_stats) -> nn.Module:
    layers = [Standardize(*input_stats)] if input_stats is not None else []
    return nn.Sequential(*layers, nn.Linear(in_features, hidden), nn.ReLU(),
                         nn.Linear(hidden, hidden), nn.ReLU())


def _small_cnn(size: int, channels: int) -> tuple[nn.Module, int]:
    convs = nn.Sequential(nn.Conv2d(channels, 32, 5, stride=2), nn.ReLU(),
                          nn.Conv2d(32, 64, 5, stride=2), nn.ReLU(),
                          nn.Conv2d(64, 64, 3, stride=2), nn.ReLU(), nn.Flatten())
    with torch.no_grad():
        flat = convs(torch.zeros(1, channels, size, size)).shape[-1]
    return nn.Sequential(convs, nn.Linear(flat, 256), nn.ReLU()), 256


def _drq(size: int, channels: int) -> tuple[nn.Module, int]:
    """DrQ's encoder (Kostrikov et al., 2020): four 3x3 convolutions of 32 channels, the first
    of stride 2, each with a ReLU, then its trunk: a linear map to 50 features, layer norm and
    tanh. A 64x64 image leaves the convolutions at 25x25 (20,000 values); the smallest image
    they fit is 15x15 (7, 5, 3, 1), below the env's smallest."""
    layers = [nn.Conv2d(channels, 32, 3, stride=2), nn.ReLU()]
    for _ in range(3):
        layers += [nn.Conv2d(32, 32, 3, stride=1), nn.ReLU()]
    convs = nn.Sequential(*layers, nn.Flatten())
    with torch.no_grad():
        flat = convs(torch.zeros(1, channels, size, size)).shape[-1]
    trunk = nn.Sequential(nn.Linear(flat, DRQ_FEATURES), nn.LayerNorm(DRQ_FEATURES), nn.Tanh())
    return nn.Sequential(convs, trunk), DRQ_FEATURES


class SpatialSoftmax(nn.Module):
    """(B, K, H, W) feature maps -> (B, 2K): each map's softmax-weighted mean pixel position,
    (x, y) in [-1, 1] (left/top -1), at a learned temperature (Levine et al., 2016).

    The map's activations become a distribution over where its feature is; its mean is that
    feature's position as a number, which a convolution-then-linear stack must otherwise learn
    to read from which units fire."""

    def __init__(self, height: int, width: int):
        super().__init__()
        ys, xs = torch.meshgrid(torch.linspace(-1.0, 1.0, height),
                                torch.linspace(-1.0, 1.0, width), indexing="ij")
        self.register_buffer("grid", torch.stack([xs.reshape(-1), ys.reshape(-1)], dim=1))
        self.log_temperature = nn.Parameter(torch.zeros(()))

    def forward(self, maps: torch.Tensor) -> torch.Tensor:
        weights = torch.softmax(maps.flatten(2) / self.log_temperature.exp(), dim=-1)
        return (weights @ self.grid).flatten(1)  # (B, K, H*W) @ (H*W, 2)


def _keypoints(size: int, channels: int) -> tuple[nn.Module, int]:
    """A 5x5 stride-2 convolution and two 3x3 ones of 32 channels (a 64x64 image leaves them at
    26x26), a 1x1 convolution to `KEYPOINTS` maps, their spatial softmax (2 * `KEYPOINTS`
    coordinates), then a linear layer of `KEYPOINT_HIDDEN` ReLU units."""
    convs = nn.Sequential(nn.Conv2d(channels, 32, 5, stride=2), nn.ReLU(),
                          nn.Conv2d(32, 32, 3), nn.ReLU(), nn.Conv2d(32, 32, 3), nn.ReLU(),
                          nn.Conv2d(32, KEYPOINTS, 1))
    with torch.no_grad():
        _, _, height, width = convs(torch.zeros(1, channels, size, size)).shape
    return nn.Sequential(convs, SpatialSoftmax(height, width),
                         nn.Linear(2 * KEYPOINTS, KEYPOINT_HIDDEN), nn.ReLU()), KEYPOINT_HIDDEN


def _resnet(name: str, channels: int) -> tuple[nn.Module, int]:
    """torchvision's ResNet, untrained, its 7x7 stride-2 stem replaced by a 3x3 stride-1 one.

    With the max-pool kept, a 64x64 image reaches the first residual stage at 32x32, as a CIFAR
    image does in the CIFAR ResNets (ImageNet's stem would leave 16x16).

    Batch norm is replaced by group norm (same affine parameters, no running statistics): the
    collector runs the network on one observation at a time, where batch statistics are
    meaningless, and Q-learning's batches are not i.i.d. enough for them anyway.
    """
    net = getattr(torchvision.models, name)(weights=None, norm_layer=_group_norm)
    net.conv1 = nn.Conv2d(channels, 64, kernel_size=3, stride=1, padding=1, bias=False)
    features = net.fc.in_features
    net.fc = nn.Identity()
    return net, features


def _group_norm(channels: int) -> nn.GroupNorm:
    return nn.GroupNorm(min(32, channels), channels)


def make_encoder(name: str, obs_shape: tuple[int, ...], hidden: int = 256,
                 input_stats: tuple | None = None, precision: str = "float32") -> _FlattenBatch:
    """The encoder `name` for observations of shape `obs_shape`; `.features` is its output size.

    `input_stats`, a (mean, std) pair of shape `obs_shape`, standardises state vectors first:
    the state mixes radians with centimetre-scale offsets that decide a grasp. `precision`
    (`PRECISIONS`) is the arithmetic of an image encoder's body; an MLP is always float32.
    """
    if name not in ENCODERS:
        raise ValueError(f"model must be one of {ENCODERS}, got {name!r}")
    if precision not in PRECISIONS:
        raise ValueError(f"precision must be one of {PRECISIONS}, got {precision!r}")
    is_image = len(obs_shape) == 3
    if is_image != (name in IMAGE_ENCODERS):
        kind = "an image" if is_image else "a state vector"
        raise ValueError(f"model {name!r} cannot encode {kind} of shape {obs_shape}; use "
                         f"{'one of ' + str(IMAGE_ENCODERS) if is_image else 'mlp'}")
    if name == "mlp":
        return _FlattenBatch(_mlp(obs_shape[0], hidden, input_stats), 1, hidden, image=False)
    size, channels = obs_shape[0], obs_shape[-1]
    if name == "cnn":
        body, features = _small_cnn(size, channels)
    elif name == "drq":
        body, features = _drq(size, channels)
    elif name == "keypoints":
        body, features = _keypoints(size, channels)
    else:
        body, features = _resnet(name, channels)
    return _FlattenBatch(body, 3, features, image=True, bfloat16=precision == "bfloat16")


def parameter_count(module: nn.Module) -> int:
    """Number of parameters of `module`."""
    return sum(p.numel() for p in module.parameters())


def parameter_megabytes(module: nn.Module) -> float:
    """Memory of `module`'s parameters and buffers, MB (2**20 bytes)."""
    tensors = list(module.parameters()) + list(module.buffers())
    return sum(t.numel() * t.element_size() for t in tensors) / 2**20
