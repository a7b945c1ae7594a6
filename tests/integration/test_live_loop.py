"""The closed loop over two consecutive trials, the whole pipeline in the test process (lock-step, loopback).

What a user of the live robot meets, in miniature: each trial makes its saccade to the ball and then keeps
looking there (no second saccade, the eyes stay on the ball), every stage answers the same trials, and every
payload that crossed the bus is valid against proto/schema.json as a client in another language would read it.
"""

from __future__ import annotations

import threading
from collections import defaultdict

import msgpack
import pytest
import zenoh
from pipeline_run import run_scenarios
from schema_check import accepts

from deixis_experiment.launcher import ThreadLauncher
from deixis_experiment.runner import ExperimentConfig, Run
from deixis_proto import TOPICS
from deixis_runtime.testing import loopback

TYPES = {f"deixis/{suffix}": t.type.__name__ for suffix, t in TOPICS.items()}
STAGE_KEYS = ("scene/truth", "objects", "features/edges", "features/flow",
              "pointing", "attention/ack")


class Tap:
    """Every payload on deixis/** as plain msgpack (no project decoder): trials seen per key, schema failures."""

    def __init__(self, session: zenoh.Session) -> None:
        self.lock = threading.Lock()
        self.trials: dict[str, set[int]] = defaultdict(set)
        self.checked: dict[str, int] = defaultdict(int)
        self.invalid: list[tuple[str, str]] = []
        self.sub = session.declare_subscriber("deixis/**", self._on)

    def _on(self, sample: zenoh.Sample) -> None:
        key = str(sample.key_expr)
        type_name = TYPES.get(key)
        if type_name is None:
            return
        raw = msgpack.unpackb(sample.payload.to_bytes(), raw=False)
        ok = accepts(type_name, raw)
        with self.lock:
            self.checked[key] += 1
            self.trials[key].add(raw["stamp"].get("trial", 0))
            if not ok:
                self.invalid.append((key, repr(raw)[:200]))


@pytest.fixture(scope="module")
def two_trials(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("loop")
    with loopback() as net:
        launcher = ThreadLauncher(net)
        tap = Tap(net.bus("tap").session)
        cfg = ExperimentConfig(scenarios=("congruent",), trials=2, seed=3, duration_s=1.5, settle_s=5.0, out=tmp,
                               viewer="off")
        try:
            run = Run(cfg, launcher, net.bus("experiment"))
            run.start_stages()
            result = run.scenario("congruent")
        finally:
            launcher.stop_all()
        tap.sub.undeclare()
    return result, tap


def test_each_of_two_trials_makes_one_saccade_and_lands_on_the_ball(two_trials):
    result, _ = two_trials
    rows = result["per_trial"]
    assert [r["trial"] for r in rows] == [0, 1]
    for r in rows:
        assert r["saccades"] == 1, r["saccade_list"]
        assert r["saccade_list"][0]["winner"] == "ball"
        assert r["landing_error_deg"] is not None and r["landing_error_deg"] < 3.0, r
        assert r["on_ball_share"] is not None and r["on_ball_share"] >= 0.9, r
        assert r["final_error_deg"] < 3.0


def test_every_stage_saw_the_same_trials(two_trials):
    _, tap = two_trials
    seen = {k: tap.trials[f"deixis/{k}"] for k in STAGE_KEYS}
    assert all(s == {0, 1} for s in seen.values()), seen


def test_every_payload_on_the_bus_fits_the_schema(two_trials):
    _, tap = two_trials
    assert all(tap.checked[f"deixis/{k}"] > 50 for k in STAGE_KEYS), dict(tap.checked)
    assert tap.checked["deixis/camera/left"] > 50 and tap.checked["deixis/attention/saccade"] >= 2
    assert tap.invalid == []


@pytest.fixture(scope="module")
def following(tmp_path_factory):
    """robot_sim's two_objects scene, one trial in lock-step: the person points at the blue ball, holds, then
    points anew at the green one (`deixis experiment --scenarios two_objects` and the live bench run more)."""
    return run_scenarios(scenarios=("two_objects",), trials=1, seed=0,
                         out=tmp_path_factory.mktemp("two"))["two_objects"]


def test_the_robot_follows_the_second_gesture_to_the_other_object(following):
    """The eyes end on the green ball, reached by a saccade after the second point began, and they are on the
    object pointed at now in most frames after the first fixation."""
    assert following["followed_second_gesture"] == 1, following["per_trial"]
    assert following["second_hold_to_saccade_s"]["max"] < 1.0
    assert following["on_pointed_share"] >= 0.6, following["on_pointed_frames"]
    for r in following["per_trial"]:
        assert r["saccade_list"][0]["landing_error_deg"] < 3.0  # the first saccade: on the blue ball
        assert 2 <= r["saccades"] <= 4, r["saccade_list"]
