"""The pipeline paired with the field model on the same trials, and the replays that say which stage explains it.

The replays on hand-made records first (no bus): an angle set to the truth, the held continuation where the
scene had stopped, no continuation where it still moved. Then a tiny run of the whole pipeline in process (two
incongruent trials, real services on a loopback router): the pairs, the parts adding up trial by trial, and the
table that prints them.
"""

from __future__ import annotations

import math
from pathlib import Path

import pytest
from pipeline_run import run_scenarios

from deixis_experiment.observer import TrialRecord
from deixis_experiment.paired import counterfactual_onset, still_from_step
from deixis_experiment.report import table
from deixis_fields.service.record import InputRecord, replay
from deixis_fields.spec import ModelSpec, ProtocolSpec
from deixis_fields.trial import TrialSetup, run_condition
from deixis_proto import SceneTruth, Stamp

BALL = -2 * math.pi / 3
POINTED = -math.pi / 6


def _record(tmp: Path, name: str, segments: list[tuple[int, int, dict]], release_at: int | None = None) -> Path:
    rec = InputRecord("paper", seed=0, trial=1)
    for a, b, held in segments:
        if release_at == a:
            rec.release(a, ["p", "ptr"])
        rec.add(a, b, {"object": None, "edge": None, "flow": None, "fixation": None, **held})
    path = tmp / f"{name}.json"
    rec.write(path)
    return path


def _onset(path: Path) -> int | None:
    events, _, _ = replay(path)
    return events[0].onset if events else None


def test_an_angle_set_to_the_truth_replays_as_a_record_made_with_it(tmp_path):
    off = {"object": (BALL + 0.3, 1.0), "edge": (POINTED - 0.3, 1.0)}
    true = {"object": (BALL, 1.0), "edge": (POINTED, 1.0)}
    seen = _record(tmp_path, "seen", [(0, 100, {"object": off["object"]}), (100, 3000, off)])
    made = _record(tmp_path, "made", [(0, 100, {"object": true["object"]}), (100, 3000, true)])
    assert counterfactual_onset(seen, 3000, 0) == (_onset(seen), "saccade")  # nothing set: the record itself
    onset, how = counterfactual_onset(seen, 3000, 0, BALL, POINTED)
    assert how == "saccade" and onset == _onset(made) and onset != _onset(seen)


def test_past_the_pipelines_saccade_the_still_scene_is_held_and_a_moving_one_is_not_known(tmp_path):
    # the pipeline saccaded at once (its record's inputs end at step 250, where the eyes moved: the release);
    # the ball alone takes longer than that
    before = {"object": (BALL, 1.0), "flow": (BALL, 1.0)}
    path = _record(tmp_path, "cut", [(0, 250, before), (250, 400, {"fixation": (0.0, 7.0)})], release_at=250)
    held = _record(tmp_path, "held", [(0, 250, before), (250, 3000, {"object": (BALL, 1.0)})])
    onset, how = counterfactual_onset(path, 3000, still_from=0)
    assert how == "extended" and onset == _onset(held) and onset > 250  # flow off: a holding hand does not move
    assert counterfactual_onset(path, 3000, still_from=300) == (None, "not_replayable")
    assert counterfactual_onset(path, 200, still_from=0) == (None, "censored")


def test_the_scene_is_still_from_the_frame_after_the_hand_last_moved():
    t = TrialRecord(0)
    for seq, (time_s, phase) in enumerate([(0.0, "rest"), (0.1, "transport"), (0.3, "transport"), (0.333, "hold")]):
        t.truths[seq] = SceneTruth(stamp=Stamp(seq, time_s, 0), scenario="x", ball_angle_rad=BALL, ball_px=(1.0, 1.0),
                                   pointed_angle_rad=POINTED, phase=phase, gaze_to_ball_deg=10.0)
    assert still_from_step(t) == 333
    assert still_from_step(TrialRecord(1)) == 0


@pytest.fixture(scope="module")
def incongruent(tmp_path_factory) -> dict:
    """Two incongruent trials through the whole pipeline, in process, on the default window (the protocol's)."""
    return run_scenarios(scenarios=("incongruent",), trials=2, seed=0,
                         out=tmp_path_factory.mktemp("p"))["incongruent"]


def test_the_pipeline_and_the_model_are_paired_trial_by_trial(incongruent):
    p = incongruent["paired"]
    window = ProtocolSpec.load("paper").condition("incongruent").t_max
    assert p["paired"] and p["window"] == window == incongruent["window_steps"] and p["trials"] == 2
    rows = {r["trial"]: r for r in p["per_trial"]}
    assert [rows[k]["pipeline"] for k in (0, 1)] == [t["onset_step"] for t in incongruent["per_trial"]]
    model = run_condition(TrialSetup(ModelSpec.load("paper", variant=p["variant"]), ProtocolSpec.load("paper"), 0),
                          "incongruent", 2)
    assert [rows[k]["model"] for k in (0, 1)] == [int(o) if o >= 0 else None for o in model.onset]
    assert p["protocol_matches_scene"]
    on = p["onset"]
    assert on["pipeline"]["n"] == on["model"]["n"] == 2 and "censored" in on["pipeline"]
    assert set(p["paper_percentile"]) == {"pipeline", "model"}


def test_the_parts_add_up_to_the_paired_difference_trial_by_trial(incongruent):
    p = incongruent["paired"]
    for r in p["per_trial"]:
        values = [r[k] for k in ("pipeline", "object_true", "all_true", "model")]
        if any(v is None or (isinstance(v, float) and math.isnan(v)) for v in values):
            continue  # censored or not replayable: a bound, not a part
        pipe, obj, true, model = values
        assert (pipe - obj) + (obj - true) + (true - model) == pipe - model
    d = p["difference"]
    assert set(d) == {"pipeline_minus_model", "perception_angle", "gesture_angles", "front_end_timing"}
    assert d["pipeline_minus_model"]["n"] == 2 and d["pipeline_minus_model"]["ci"].startswith("sign test")
    assert p["explained_by"]["component"] in ("perception_angle", "gesture_angles", "front_end_timing")


def test_the_table_prints_the_paired_block(incongruent):
    text = table([incongruent])
    assert "the pipeline against the field model on the same trials" in text
    lines = text.splitlines()
    header = next(i for i, ln in enumerate(lines) if ln.split()[:3] == ["scenario", "n", "pipeline"])
    row = lines[header + 2].split()
    assert row[0] == "incongruent" and row[1] == "2"  # n: the pairs
    assert "  incongruent: no paired difference shown (its CI holds 0, or there is none below 6 trials)" in text
    assert "paper pctl P / M" in text
