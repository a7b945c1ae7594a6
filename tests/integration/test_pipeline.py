"""The whole pipeline inside the test process: every service's real shell in a thread, on a loopback router.

robot_sim -> perception -> features -> gesture_nets -> fields -> robot_sim's motor control, in lock-step.
"""

from __future__ import annotations

import math
from pathlib import Path

import pytest
from pipeline_run import run_scenarios


def run_in_process(tmp: Path, scenarios: tuple[str, ...], seed: int, duration_s: float = 1.6) -> list[dict]:
    results = run_scenarios(scenarios=scenarios, trials=1, seed=seed, duration_s=duration_s, out=tmp)
    return [results[name] for name in scenarios]


@pytest.fixture(scope="module")
def congruent(tmp_path_factory) -> dict:
    return run_in_process(tmp_path_factory.mktemp("congruent"), ("congruent",), seed=3)[0]


def test_congruent_saccade_goes_to_the_ball(congruent):
    trial = congruent["per_trial"][0]
    assert congruent["saccades"] == 1, congruent
    assert trial["winner"] == "ball"
    assert abs(trial["angle_rad"] - trial["ball_angle_rad"]) < math.radians(20)
    assert trial["landing_error_deg"] is not None and trial["landing_error_deg"] < 8.0
    assert 0 < trial["onset_step"] < 1600


def test_the_bus_adds_nothing_to_the_field_model(congruent):
    replay = congruent["replay"]
    assert replay["checked"] == 1 and replay["same_onset"] == 1, replay
    assert congruent["noise_method"] == "convolved"  # the fields service's, asked over the bus


def test_figure_is_written(congruent):
    assert Path(congruent["figure"]).stat().st_size > 10_000


def test_same_seed_same_onset(tmp_path, congruent):
    again = run_in_process(tmp_path, ("congruent",), seed=3)[0]
    assert again["per_trial"][0]["onset_step"] == congruent["per_trial"][0]["onset_step"]
