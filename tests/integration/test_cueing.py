"""The pointing-cueing task through the whole pipeline in the test process (lock-step, loopback): a small run.

One cue kind at SOA 100 ms, one trial a cell, cued left (the slow tier adds its mirror image; the other kinds
are the same code with other gestures, and the field model's own tests run them all): robot_sim renders the
fixation mark, the cue and then the target; perception, features, gesture_nets and fields (the cueing model, as
`deixis experiment --task cueing` runs it) run as in `deixis experiment`. A trial ends 0.1 s after its first
saccade: the winner is the commanded angle's, so the landing need not be watched.
"""

from __future__ import annotations

import math

import pytest

from deixis_experiment.launcher import ThreadLauncher
from deixis_experiment.runner import ExperimentConfig, Run
from deixis_lab.cueing.pipeline import FIELDS, PERCEPTION, run_task, tabulate
from deixis_runtime.testing import loopback

KINDS, SOAS = ("dynamic",), (100,)


@pytest.fixture(scope="module", params=[pytest.param(1, id="left"),
                                        pytest.param(2, id="both-sides", marks=pytest.mark.slow)])
def cueing(request):
    trials = request.param
    with loopback() as net:
        launcher = ThreadLauncher(net)
        cfg = ExperimentConfig(scenarios=("cueing",), trials=trials, seed=0, viewer="off", settle_s=0.1,
                               settings={"perception": PERCEPTION, "fields": FIELDS})
        try:
            run = Run(cfg, launcher, net.bus("experiment"))
            run.start_stages()
            scored, details = run_task(run, trials, 0, kinds=KINDS, soas=SOAS)
        finally:
            launcher.stop_all()
    return scored, details, tabulate(scored), trials


def test_every_condition_ran_its_trials(cueing):
    _, details, (cells, effects), trials = cueing
    assert len(details) == len(KINDS) * 2 * trials  # congruent / incongruent, cued left (and right)
    for d in details:
        assert [r["trial"] for r in d["per_trial"]] == [0] and d["per_trial"][0]["frames"] > 20, d
    assert [(c.kind, c.congruent, c.trials) for c in cells] == [
        (k, con, trials) for k in KINDS for con in (True, False)]
    assert [(e.kind, e.soa) for e in effects] == [(k, 100) for k in KINDS]


def test_latencies_are_measured_from_the_target_onset(cueing):
    """No first saccade comes before the target (the fixation mark holds the eyes, the hidden ball draws none),
    and a latency is the onset minus step 601, the first step the ball shown at 0.6 s drives the fields."""
    scored, details, (cells, _), _ = cueing
    assert sum(c.anticipations for c in cells) == 0
    for d in details:
        assert d["target_step"] == 601
        (r,) = d["per_trial"]
        (lat,) = next(v for c, v in scored.items() if c.name == d["condition"])[0]
        if r["onset_step"] is not None and r["winner"] == "ball":
            assert r["onset_step"] > 601 and lat == r["onset_step"] - 601, d
        else:
            assert math.isnan(lat), d


def test_first_saccades_go_to_the_target(cueing):
    """The target is the only object once it is shown: the robot's first look goes to it."""
    _, _, (cells, _), _ = cueing
    assert sum(c.to_target for c in cells) >= 0.75 * sum(c.trials for c in cells), cells


def test_the_front_end_reads_the_cue_and_not_the_fixation(cueing):
    """The gesture networks say nothing while only the fixation mark is in view, and read a static hand's
    finger on the cued side during its cue (3 frames at SOA 100 ms)."""
    _, details, _, _ = cueing
    for d in details:
        fix, cue = d["gesture_nets"]["fixation"], d["gesture_nets"]["cue"]
        assert fix["frames"] == 15 and fix["edge"] + fix["flow"] <= 1, d
        assert cue["frames"] == 3, d
        if d["kind"] == "static":
            assert cue["edge_on_cued_side"] >= 2 and cue["flow"] <= 1, d
