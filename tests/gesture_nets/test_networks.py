"""The paper's shapes with PyBrain's semantics, seeded, and a save/load round trip."""

import numpy as np
import pytest
import torch
from torch import nn

from deixis_gesture_nets.networks import build, load, save


def test_edge_net_is_196_49_8_with_sigmoid_hidden_and_linear_out() -> None:
    net = build("edge")
    linear = [m for m in net.layers if isinstance(m, nn.Linear)]
    assert [(m.in_features, m.out_features) for m in linear] == [(196, 49), (49, 8)]
    assert isinstance(net.layers[1], nn.Sigmoid) and all(m.bias is not None for m in linear)
    assert net(torch.zeros(5, 196)).shape == (5, 8)


def test_flow_net_is_a_biased_linear_392_8() -> None:
    net = build("flow")
    assert len(net.layers) == 1 and net.layers[0].in_features == 392 and net.layers[0].out_features == 8
    assert net.parameter_count() == 392 * 8 + 8


def test_seed_decides_the_initial_weights() -> None:
    a, b, c = build("edge", seed=1), build("edge", seed=1), build("edge", seed=2)
    x = torch.rand(3, 196, generator=torch.Generator().manual_seed(0))
    assert torch.equal(a(x), b(x)) and not torch.equal(a(x), c(x))


def test_wrong_width_and_kind_raise() -> None:
    with pytest.raises(ValueError, match="196 inputs"):
        build("edge")(torch.zeros(1, 392))
    with pytest.raises(ValueError, match="kind"):
        build("gabor")


def test_save_load_round_trip(tmp_path) -> None:
    net = build("edge", seed=3)
    save(net, tmp_path / "edge.pt", {"note": "x"})
    back, meta = load(tmp_path / "edge.pt")
    x = torch.rand(2, 196)
    assert torch.equal(net(x), back(x)) and meta["note"] == "x"
    with pytest.raises(FileNotFoundError):
        load(tmp_path / "missing.pt")
    (tmp_path / "edge.json").write_text('{"spec": {"kind": "flow", "inputs": 392, "hidden": 0, "outputs": 8}}')
    with pytest.raises(ValueError, match="do not fit"):
        load(tmp_path / "edge.pt")
    assert np.isfinite(back(x).detach().numpy()).all()
