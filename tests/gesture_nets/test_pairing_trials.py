"""A new trial (seq back to 0) is paired afresh, not taken for duplicates of the last trial's frames."""

from __future__ import annotations

from deixis_gesture_nets.pairing import Pairer


def test_a_second_trial_with_seq_from_0_is_answered():
    p = Pairer(max_wait_s=1.0)
    for seq in range(5):
        assert [x.seq for x in p.add_edges(seq, f"e{seq}", 0.0)] == []
        (pair,) = p.add_flow(seq, f"f{seq}", 0.0)
        assert (pair.seq, pair.complete) == (seq, True)
    assert p.add_edges(3, "again", 0.0) == [] and p.duplicates == 1  # a resend in the same trial
    assert p.add_edges(0, "e0'", 1.0) == []
    (pair,) = p.add_flow(0, "f0'", 1.0)
    assert (pair.seq, pair.edges, pair.flow, pair.complete) == (0, "e0'", "f0'", True)


def test_pending_edges_of_the_old_trial_are_answered_when_a_new_one_starts():
    p = Pairer(max_wait_s=10.0)
    for seq in range(3):
        p.add_edges(seq, f"e{seq}", 0.0)
        p.add_flow(seq, f"f{seq}", 0.0)
    p.add_edges(3, "e3", 0.0)  # its flow never comes
    out = p.add_edges(0, "new", 0.5)
    assert [(x.seq, x.edges, x.complete) for x in out] == [(3, "e3", False)]
