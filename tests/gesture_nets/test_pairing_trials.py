"""Trials are told apart by the stamp's trial id, never by "seq went back to 0"."""

from __future__ import annotations

import logging
from types import SimpleNamespace

from deixis_gesture_nets.pairing import Pair, Pairer
from deixis_gesture_nets.service import GestureNetsService
from deixis_proto import Stamp


def both(p: Pairer, key: tuple[int, int], t: float = 0.0) -> list[Pair]:
    return [*p.add_edges(key, f"e{key}", t), *p.add_flow(key, f"f{key}", t)]


def test_a_second_trial_with_seq_from_0_is_answered() -> None:
    p = Pairer(max_wait_s=1.0)
    for seq in range(5):
        (pair,) = both(p, (0, seq))
        assert (pair.key, pair.complete) == ((0, seq), True)
    assert p.add_edges((0, 3), "again", 0.0) == [] and p.duplicates == 1  # a resend in the same trial
    (pair,) = both(p, (1, 0), 1.0)
    assert (pair.trial, pair.seq, pair.edges, pair.flow) == (1, 0, "e(1, 0)", "f(1, 0)")
    assert (p.trial, p.trials) == (1, 2)


def test_a_missed_frame_0_does_not_drop_the_next_trial() -> None:
    """The old rule waited for seq 0 to start a trial; frames 1.. of a new trial looked like resends."""
    p = Pairer(max_wait_s=1.0)
    for seq in range(5):
        both(p, (0, seq))
    answered = [pair.key for seq in range(1, 5) for pair in both(p, (1, seq))]
    assert answered == [(1, s) for s in range(1, 5)] and p.duplicates == 0


def test_a_half_of_an_older_trial_is_dropped_and_counted() -> None:
    p = Pairer(max_wait_s=1.0)
    both(p, (2, 0))
    assert both(p, (1, 7)) == [] and p.stale_trial == 2  # its edges and its flow, each counted
    (pair,) = both(p, (2, 1))
    assert pair.key == (2, 1)


def test_pending_edges_of_the_old_trial_are_answered_when_a_new_one_starts() -> None:
    p = Pairer(max_wait_s=10.0)
    for seq in range(3):
        both(p, (0, seq))
    p.add_edges((0, 3), "e3", 0.0)  # its flow never comes
    out = p.add_edges((1, 0), "new", 0.5)
    assert [(x.key, x.edges, x.complete) for x in out] == [((0, 3), "e3", False)]
    assert p.add_flow((0, 3), "late", 0.6) == [] and p.stale_trial == 1


def test_after_a_pause_frames_far_behind_the_newest_are_skipped() -> None:
    """Frames more than `max_lag_s` (stamp time) behind the newest of the current trial are skipped, counted;
    an older trial's last frames, answered when the new trial starts, are not; a restarted source starts
    afresh (its trial 0 is not measured against the old stream's trial 0)."""
    pairer = Pairer()
    shell = SimpleNamespace(config=SimpleNamespace(max_lag_s=1.0), skipped_stale=0, _skipping=0, pairer=pairer,
                            log=logging.getLogger("test"))

    def stamp(trial: int, t: float, run: int = 0) -> Stamp:
        return Stamp(seq=round(t * 30), sim_time_s=t, trial=trial, run=run)

    def pair(trial: int, t: float) -> Pair:
        return Pair((trial, round(t * 30)), SimpleNamespace(stamp=stamp(trial, t)), None, False)

    pairer.add_edges((3, 300), SimpleNamespace(stamp=stamp(3, 10.0, run=1)), 0.0)  # the newest half seen: t = 10
    stale = GestureNetsService.stale
    assert [stale(shell, pair(3, t)) for t in (2.0, 8.5, 9.5, 10.0)] == [True, True, False, False]
    assert shell.skipped_stale == 2 and shell._skipping == 0
    assert not stale(shell, pair(2, 0.0))
    pairer.add_edges((3, 0), SimpleNamespace(stamp=stamp(3, 0.0, run=2)), 0.0)  # the source restarted
    assert not stale(shell, pair(3, 2.0))  # the old newest time no longer holds


def test_a_restarted_source_counting_from_trial_0_again_is_followed() -> None:
    """robot_sim started anew (per scenario, after a crash) stamps trial 0 again: after `restart_after` halves
    in a row of that older trial it becomes the current one, and those halves are paired, not lost."""
    p = Pairer(max_wait_s=10.0, restart_after=4)
    for seq in range(3):
        both(p, (4, seq))
    p.add_edges((4, 3), "e3", 0.0)  # pending when the source restarts
    answered = [pair.key for seq in range(4) for pair in both(p, (0, seq))]
    assert answered == [(4, 3), (0, 0), (0, 1), (0, 2), (0, 3)]
    assert (p.trial, p.restarts, p.stale_trial) == (0, 1, 0)
    assert [pair.key for pair in both(p, (1, 0))] == [(1, 0)]  # and its next trial goes on as usual


def test_a_new_run_of_the_source_restarts_at_once_and_a_retired_runs_straggler_is_stale():
    from types import SimpleNamespace

    from deixis_gesture_nets.pairing import Pairer

    def half(trial, seq, run):
        return SimpleNamespace(stamp=SimpleNamespace(trial=trial, seq=seq, run=run))

    p = Pairer()
    for seq in range(3):
        p.add_edges((2, seq), half(2, seq, 5), 0.0)
        assert len(p.add_flow((2, seq), half(2, seq, 5), 0.0)) == 1
    p.add_edges((0, 0), half(0, 0, 6), 0.0)  # restarted: trial 0 of a new run, taken at once
    out = p.add_flow((0, 0), half(0, 0, 6), 0.0)
    assert [x.key for x in out] == [(0, 0)] and p.restarts == 1 and p.trial == 0
    assert p.add_edges((2, 3), half(2, 3, 5), 0.0) == [] and p.stale_trial == 1
