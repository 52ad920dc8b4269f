"""The image encoders beyond the small CNN (`drq`, `keypoints`) and the proprioception head:
layers, shapes and the options that choose them."""
from __future__ import annotations

import pytest
import torch
from torch import nn

from marl_arm.cli import main as cli_main
from marl_arm.models import JointNetwork, SingleNetwork, make_encoder, parameter_count
from marl_arm.models.encoders import (
    DRQ_FEATURES,
    ENCODERS,
    IMAGE_ENCODERS,
    KEYPOINT_HIDDEN,
    KEYPOINTS,
    SpatialSoftmax,
)
from marl_arm.trainers import TrainConfig


def test_drq_is_four_3x3_convolutions_then_a_normalised_tanh_trunk():
    encoder = make_encoder("drq", (64, 64, 3))
    convs = [m for m in encoder.modules() if isinstance(m, nn.Conv2d)]
    assert [(c.in_channels, c.out_channels, c.kernel_size, c.stride) for c in convs] == \
        [(3, 32, (3, 3), (2, 2))] + [(32, 32, (3, 3), (1, 1))] * 3
    linear = [m for m in encoder.modules() if isinstance(m, nn.Linear)]
    assert [(m.in_features, m.out_features) for m in linear] == [(32 * 25 * 25, DRQ_FEATURES)]
    assert any(isinstance(m, nn.LayerNorm) for m in encoder.modules())
    assert encoder.features == DRQ_FEATURES == 50
    # 4 convolutions (3*32*9 + 3 * 32*32*9 weights, 4 * 32 biases), the linear, the norm
    assert parameter_count(encoder) == (864 + 3 * 9216 + 128) + (20000 * 50 + 50) + 100


@pytest.mark.parametrize("leading", [(1,), (128,), (4, 3), ()])
def test_drq_encodes_uint8_images_with_any_leading_dimensions(leading):
    encoder = make_encoder("drq", (64, 64, 3))
    images = torch.randint(0, 256, (*leading, 64, 64, 3), dtype=torch.uint8)
    features = encoder(images)
    assert features.shape == (*leading, DRQ_FEATURES)
    assert features.abs().max() <= 1.0  # tanh


@pytest.mark.parametrize("size", [15, 32, 84])
def test_drq_fits_every_image_size_from_its_smallest(size):
    network = SingleNetwork("drq", (size, size, 3), 27)
    assert network(torch.zeros(2, size, size, 3, dtype=torch.uint8)).shape == (2, 27)
    joint = JointNetwork("drq", (size, size, 3), 3, 3, shared_image=True)
    assert joint(torch.zeros(2, 3, size, size, 3, dtype=torch.uint8)).shape == (2, 3, 3)


def test_the_model_option_offers_drq(capsys):
    assert "drq" in ENCODERS and "drq" in IMAGE_ENCODERS
    config = TrainConfig.from_options(obs_type="pixels", model="drq")
    assert config.model == "drq"
    with pytest.raises(SystemExit):
        cli_main(["train", "--help"])
    assert "drq" in capsys.readouterr().out
    with pytest.raises(ValueError, match="does not fit"):
        TrainConfig.from_options(model="drq")  # state


PROPRIO_STATS = (torch.full((12,), 0.5), torch.full((12,), 2.0))


@pytest.mark.parametrize("share_params", [True, False])
def test_a_network_reads_the_proprioception_beside_the_image(share_params):
    """With proprioception statistics the head reads the standardised proprioception too: the
    outputs move with it, each agent's with its own, and keep their shapes."""
    torch.manual_seed(0)
    images = torch.randint(0, 256, (5, 3, 32, 32, 3), dtype=torch.uint8)
    proprio = torch.randn(5, 3, 12)
    single = SingleNetwork("cnn", (32, 32, 3), 27, proprio_stats=PROPRIO_STATS)
    out = single(images[:, 0], proprio[:, 0])
    assert out.shape == (5, 27)
    assert not torch.allclose(out, single(images[:, 0], proprio[:, 0] + 1.0))
    joint = JointNetwork("cnn", (32, 32, 3), 3, 3, share_params=share_params, shared_image=True,
                         proprio_stats=PROPRIO_STATS)
    out = joint(images, proprio)
    assert out.shape == (5, 3, 3)
    moved = proprio.clone()
    moved[:, 1] += 1.0
    changed = ~torch.isclose(joint(images, moved), out).all(-1)
    assert changed[:, 1].all() and not changed[:, [0, 2]].any()


def test_proprio_standardisation_is_part_of_the_network():
    network = SingleNetwork("cnn", (32, 32, 3), 4, proprio_stats=PROPRIO_STATS)
    state = network.state_dict()
    assert torch.equal(state["head.standardize.mean"], PROPRIO_STATS[0])
    assert torch.equal(state["head.standardize.var"], PROPRIO_STATS[1].square())


def test_spatial_softmax_finds_each_maps_peak():
    """A map that is high at one pixel gives that pixel's (x, y) in [-1, 1], left/top -1."""
    softmax = SpatialSoftmax(5, 9)
    maps = torch.zeros(2, 3, 5, 9)
    peaks = [[(0, 0), (4, 8), (2, 4)], [(1, 6), (3, 2), (0, 8)]]
    for b, per_map in enumerate(peaks):
        for k, (row, col) in enumerate(per_map):
            maps[b, k, row, col] = 50.0
    points = softmax(maps).reshape(2, 3, 2)
    expected = torch.tensor([[[-1 + 2 * col / 8, -1 + 2 * row / 4] for row, col in per_map]
                             for per_map in peaks])
    assert torch.allclose(points, expected, atol=1e-4)
    assert torch.allclose(softmax(torch.zeros(1, 1, 5, 9)), torch.zeros(1, 2), atol=1e-6)


@pytest.mark.parametrize("size", [16, 64])
def test_the_keypoint_encoder_reduces_an_image_to_points_then_features(size):
    encoder = make_encoder("keypoints", (size, size, 3))
    assert encoder.features == KEYPOINT_HIDDEN
    softmax = next(m for m in encoder.modules() if isinstance(m, SpatialSoftmax))
    assert softmax.grid.shape[1] == 2
    maps = [m for m in encoder.modules() if isinstance(m, nn.Conv2d)][-1]
    assert maps.out_channels == KEYPOINTS and maps.kernel_size == (1, 1)
    images = torch.randint(0, 256, (4, 2, size, size, 3), dtype=torch.uint8)
    assert encoder(images).shape == (4, 2, KEYPOINT_HIDDEN)
    assert TrainConfig.from_options(obs_type="pixels_proprio", model="keypoints").model == \
        "keypoints"


def test_the_hidden_layer_head_is_one_relu_layer_between_features_and_outputs():
    network = SingleNetwork("cnn", (32, 32, 3), 27, hidden_head=True)
    layers = [m for m in network.head.modules() if isinstance(m, nn.Linear)]
    assert [(m.in_features, m.out_features) for m in layers] == [(256, 256), (256, 27)]
    assert isinstance(SingleNetwork("cnn", (32, 32, 3), 27).head, nn.Linear)
    joint = JointNetwork("cnn", (32, 32, 3), 3, 3, shared_image=True, hidden_head=True)
    assert joint(torch.zeros(2, 3, 32, 32, 3, dtype=torch.uint8)).shape == (2, 3, 3)


@pytest.mark.parametrize("model", ["cnn", "drq"])
def test_a_bfloat16_encoder_computes_in_bfloat16_and_gives_float32_features(model):
    """Its float32 weights, run under autocast: features within bfloat16's rounding of the
    float32 encoder's with the same weights, gradients float32."""
    torch.manual_seed(0)
    exact = make_encoder(model, (64, 64, 3))
    fast = make_encoder(model, (64, 64, 3), precision="bfloat16")
    fast.load_state_dict(exact.state_dict())
    images = torch.randint(0, 256, (2, 5, 64, 64, 3), dtype=torch.uint8)
    reference, features = exact(images), fast(images)
    assert features.dtype == torch.float32 and features.shape == reference.shape
    assert not torch.equal(features, reference)  # it did round
    torch.testing.assert_close(features, reference, atol=0.05 * reference.abs().max().item(),
                               rtol=0.05)
    features.sum().backward()
    assert all(p.grad.dtype == torch.float32 for p in fast.parameters())


def test_precision_is_checked_by_name():
    with pytest.raises(ValueError, match=r"precision must be one of \('float32', 'bfloat16'\)"):
        TrainConfig.from_options(obs_type="pixels", model="cnn", precision="float16")
