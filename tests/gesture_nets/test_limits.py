"""`deixis gestures limits`: each variant trained, scored on its own gestures and on actors it never saw."""

import argparse

import numpy as np

from deixis_gesture_lab.limits import first_actors, run_variant
from deixis_gesture_lab.train_config import TrainConfig


def test_a_variant_is_scored_on_its_training_set_and_on_unseen_actors_and_an_ensemble_averages(small_set) -> None:
    frames, _ = small_set
    actors = np.unique(frames.actor)
    train, unseen = frames.select(frames.actor != actors[-1]), frames.select(frames.actor == actors[-1])
    row = run_variant(train, unseen, TrainConfig(epochs=3, seed=1), ensemble=2)
    assert row["train_actors"] == len(actors) - 1 and row["ensemble"] == 2 and len(row["nets"]) == 2
    for net in row["nets"]:
        assert net["train"]["frames"] > 0 and net["unseen"]["frames"] > 0
    assert 0 <= row["ensemble_unseen"]["median_deg"] <= 180 and row["parameters"] == 196 * 49 + 49 + 49 * 8 + 8
    half = first_actors(train, 0.5)
    assert set(np.unique(half.actor)) == {actors[0]}


def test_the_command_refuses_unseen_parts_that_share_actors(small_set, tmp_path, capsys) -> None:
    from deixis_gesture_lab.cli import register

    frames, meta = small_set
    frames.save(tmp_path / "part", meta)
    parser = argparse.ArgumentParser()
    register(parser.add_subparsers(dest="command"))
    args = parser.parse_args(["gestures", "limits", "--data", str(tmp_path / "part"), "--unseen",
                              str(tmp_path / "part"), "--epochs", "1"])
    assert args.func(args) == 2
    assert "share actors" in capsys.readouterr().err
    args = parser.parse_args(["gestures", "limits", "--data", str(tmp_path / "part"), "--unseen",
                              str(tmp_path / "part"), "--variant", "[1]"])
    assert args.func(args) == 2
    assert "JSON object" in capsys.readouterr().err


def test_variants_are_chosen_on_validation_actors_and_their_nets_can_be_kept(small_set, tmp_path) -> None:
    from deixis_gesture_nets.networks import load

    frames, _ = small_set
    a = np.unique(frames.actor)
    train, val = frames.select(frames.actor != a[-1]), frames.select(frames.actor == a[-1])
    row = run_variant(train, None, TrainConfig(epochs=2), ensemble=3, validation=val, keep=tmp_path / "0")
    assert "unseen" not in row["nets"][0] and row["nets"][0]["validation"]["frames"] > 0
    assert row["ensemble_validation"]["frames"] > 0 and [e["nets"] for e in row["ensemble_of"]] == [2]
    net, meta = load(tmp_path / "0" / "edge2.pt")
    assert meta["train"]["seed"] == 2 and net.spec.kind == "edge"


def test_the_command_needs_a_held_out_set_and_keeps_them_apart(small_set, tmp_path, capsys) -> None:
    from deixis_gesture_lab.cli import register

    frames, meta = small_set
    a = np.unique(frames.actor)
    frames.select(frames.actor != a[-1]).save(tmp_path / "train", meta)
    frames.select(frames.actor == a[-1]).save(tmp_path / "held", meta)
    parser = argparse.ArgumentParser()
    register(parser.add_subparsers(dest="command"))
    args = parser.parse_args(["gestures", "limits", "--data", str(tmp_path / "train"), "--epochs", "1"])
    assert args.func(args) == 2 and "--validation" in capsys.readouterr().err
    args = parser.parse_args(["gestures", "limits", "--data", str(tmp_path / "train"), "--validation",
                              str(tmp_path / "held"), "--unseen", str(tmp_path / "held"), "--epochs", "1"])
    assert args.func(args) == 2 and "share actors" in capsys.readouterr().err


def test_a_mirror_mean_variant_is_read_as_it_would_ship(small_set) -> None:
    frames, _ = small_set
    a = np.unique(frames.actor)
    train, val = frames.select(frames.actor != a[-1]), frames.select(frames.actor == a[-1])
    cfg = TrainConfig(epochs=2, edge_arch="grid", grid_channels=4, grid_hidden=8)
    plain = run_variant(train, None, cfg, ensemble=2, validation=val)
    mirrored = run_variant(train, None, TrainConfig(**{**cfg.__dict__, "grid_mirror_mean": True}), ensemble=2,
                           validation=val)
    assert plain["nets"][0]["validation"] != mirrored["nets"][0]["validation"]
    assert plain["ensemble_validation"] != mirrored["ensemble_validation"]
