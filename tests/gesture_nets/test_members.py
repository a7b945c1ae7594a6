"""A grid edge net that is the mean of several (`members`): built, saved, loaded, trained and shipped as one."""

import pytest
import torch

from deixis_gesture_lab.evaluation import fit_pointer
from deixis_gesture_lab.train_config import TrainConfig
from deixis_gesture_nets.networks import NetSpec, build, load, mean_of, save
from deixis_gesture_nets.pointer import Pointer


def test_a_mean_net_averages_its_members_codes_and_saves_and_loads_as_one(tmp_path) -> None:
    nets = [build("edge", seed=k, arch="grid", channels=4, hidden=8) for k in range(3)]
    mean = mean_of(nets)
    x = torch.rand(5, 196)
    with torch.no_grad():
        assert torch.allclose(mean(x), torch.stack([n(x) for n in nets]).mean(0), atol=1e-6)
    assert mean.spec.members == 3 and mean.parameter_count() == 3 * nets[0].parameter_count()
    save(mean, tmp_path / "edge.pt")
    back, meta = load(tmp_path / "edge.pt")
    assert meta["spec"]["members"] == 3
    with torch.no_grad():
        assert torch.equal(back(x), mean(x))


def test_only_grid_nets_have_members() -> None:
    with pytest.raises(ValueError, match="members"):
        NetSpec("edge", 196, 49, members=2)
    with pytest.raises(ValueError):
        mean_of([build("edge", seed=0)] * 2)
    with pytest.raises(ValueError, match="grid arch only"):
        TrainConfig(grid_members=2)


def test_fit_pointer_trains_the_members_and_can_take_the_flow_net_from_another_set(small_set) -> None:
    frames, _ = small_set
    paper = Pointer.load("paper")
    cfg = TrainConfig(epochs=2, edge_arch="grid", grid_channels=4, grid_hidden=8, grid_members=2,
                      grid_mirror_mean=True)
    pointer = fit_pointer(frames, cfg, flow_from=paper)
    assert pointer.edge_net.spec.members == 2 and len(pointer.meta["nets"]["edge_members"]) == 2
    assert pointer.edge_net.spec.mirror_mean
    assert pointer.flow_net is paper.flow_net and "flow" not in pointer.meta["nets"]
    assert pointer.thresholds.flow_min_strength == paper.thresholds.flow_min_strength
    assert pointer.estimate(frames.edges[0], frames.flow[0])["edge_strength"] >= 0


def test_members_trained_in_two_processes_are_those_trained_in_one(small_set) -> None:
    from deixis_gesture_lab.evaluation import train_members

    frames, _ = small_set
    cfg = TrainConfig(epochs=2, edge_arch="grid", grid_channels=4, grid_hidden=8, grid_members=2, seed=4)
    one, two = train_members(frames, cfg, workers=1), train_members(frames, cfg, workers=2)
    x = torch.as_tensor(frames.edges[:10])
    with torch.no_grad():
        for a, b in zip(one, two, strict=True):
            assert torch.equal(a.net(x), b.net(x))
        assert not torch.equal(one[0].net(x), one[1].net(x))


def test_limits_reads_a_trained_weight_set_without_training(small_set, tmp_path) -> None:
    from deixis_gesture_lab.limits import score_weights

    frames, _ = small_set
    cfg = TrainConfig(epochs=1, edge_arch="grid", grid_channels=4, grid_hidden=8, grid_members=2)
    fit_pointer(frames, cfg, flow_from=Pointer.load("paper")).save(tmp_path / "set", {})
    row = score_weights(str(tmp_path / "set"), {"validation": frames})
    assert row["spec"]["members"] == 2 and len(row["members"]) == 2 and row["whole"]["validation"]["frames"] > 0


def test_the_mirror_mean_reads_a_frame_and_its_mirror_and_is_mirror_equivariant(small_set) -> None:
    from deixis_gesture_nets.networks import MIRROR_CODE, mirror_edges
    from deixis_gesture_nets.tuning import decode

    frames, _ = small_set
    x = torch.as_tensor(frames.edges[:30])
    assert torch.equal(mirror_edges(x), torch.as_tensor(frames.mirrored().edges[:30]))  # the lab's mirror
    assert MIRROR_CODE == [4, 3, 2, 1, 0, 7, 6, 5]
    net = build("edge", seed=1, arch="grid", channels=4, hidden=8)
    sym = mean_of([net], mirror_mean=True)
    with torch.no_grad():
        assert torch.allclose(sym(x), 0.5 * (net(x) + net(mirror_edges(x))[:, MIRROR_CODE]), atol=1e-6)
        a, _ = decode(sym(x).numpy())
        b, _ = decode(sym(mirror_edges(x)).numpy())
    assert torch.allclose(torch.as_tensor(b), torch.atan2(torch.sin(torch.pi - torch.as_tensor(a)),
                                                          torch.cos(torch.pi - torch.as_tensor(a))), atol=1e-4)
    both = mean_of([net, build("edge", seed=2, arch="grid", channels=4, hidden=8)], mirror_mean=True)
    assert both.spec.members == 2 and both.spec.mirror_mean
    with pytest.raises(ValueError):
        NetSpec("edge", 196, 49, mirror_mean=True)


def test_combine_makes_one_weight_set_from_kept_nets(small_set, tmp_path, capsys) -> None:
    import argparse

    from deixis_gesture_lab.cli import register

    frames, meta = small_set
    frames.save(tmp_path / "part", meta)
    for k in range(2):
        save(build("edge", seed=k, arch="grid", channels=4, hidden=8), tmp_path / f"edge{k}.pt", {"seed": k})
    parser = argparse.ArgumentParser()
    register(parser.add_subparsers(dest="command"))
    args = parser.parse_args(["gestures", "combine", "--nets", str(tmp_path / "edge0.pt"), str(tmp_path / "edge1.pt"),
                              "--data", str(tmp_path / "part"), "--mirror-mean", "--out", str(tmp_path / "set")])
    assert args.func(args) == 0
    pointer = Pointer.load(tmp_path / "set")
    assert pointer.edge_net.spec.members == 2 and pointer.edge_net.spec.mirror_mean
    assert [m["seed"] for m in pointer.meta["members"]] == [0, 1] and pointer.thresholds.edge_min_strength > 0


def test_the_packaged_grid6_set_is_a_mirror_read_mean_of_six_grid_nets_beside_the_paper_flow_net() -> None:
    grid6, paper = Pointer.load("grid6"), Pointer.load("paper")
    spec = grid6.edge_net.spec
    assert spec.arch == "grid" and spec.members == 6 and spec.mirror_mean
    assert grid6.thresholds.flow_min_strength == paper.thresholds.flow_min_strength
    x = torch.zeros(1, 392)
    with torch.no_grad():
        assert torch.equal(grid6.flow_net(x), paper.flow_net(x))
    assert grid6.estimate(torch.zeros(196).numpy(), None)["gesture"] is False  # nothing seen: no gesture
