"""Edge and flow halves of a frame pair by (trial, seq), in either order, each frame answered exactly once."""

import pytest

from deixis_gesture_nets.pairing import Pairer


def test_pairs_in_either_order_once() -> None:
    p = Pairer(max_wait_s=1.0)
    assert p.add_edges((0, 1), "e1", 0.0) == []
    [pair] = p.add_flow((0, 1), "f1", 0.01)
    assert (pair.key, pair.seq, pair.edges, pair.flow, pair.complete) == ((0, 1), 1, "e1", "f1", True)
    assert p.add_flow((0, 2), "f2", 0.02) == []
    [pair] = p.add_edges((0, 2), "e2", 0.03)
    assert pair.flow == "f2"
    assert p.add_edges((0, 2), "again", 0.04) == [] and p.duplicates == 1


def test_missing_flow_is_answered_from_edges_after_the_wait() -> None:
    p = Pairer(max_wait_s=0.5)
    p.add_edges((0, 7), "e7", 0.0)
    assert p.expire(0.2) == []
    [pair] = p.expire(0.6)
    assert pair.flow is None and not pair.complete and p.edges_only == 1
    assert p.add_flow((0, 7), "late", 0.7) == []  # already answered: never twice


def test_overtaken_frames_expire_and_lone_flow_is_dropped() -> None:
    p = Pairer(max_wait_s=10.0, max_pending=4)
    p.add_flow((0, 0), "f0", 0.0)
    p.add_edges((0, 1), "e1", 0.0)
    out = p.add_edges((0, 6), "e6", 0.0)
    assert [x.seq for x in out] == [1] and p.unpaired_flow == 1


def test_bad_settings_raise() -> None:
    with pytest.raises(ValueError):
        Pairer(max_wait_s=0)
