"""The shipped weights on held-out sets generated here (new actors, angles, scenes): a floor, and silence.

The floor is looser than the cross-validated figures of docs/results/gesture-nets.md (18 gestures is a small
sample: on three such sets the edge hold median ranged 4.7-11.9 deg, the mean 12.8-17.4); it fails if the
weights are missing, stale against the features, or clearly worse than the shipped recipe's (a constant guess is
~45 deg).
"""

from pathlib import Path

import numpy as np
import pytest

from deixis_gesture_lab.metrics import summary
from deixis_gesture_nets.pointer import WEIGHTS_DIR, Pointer, feature_drift

# The evaluation behind the held-out figures: kept beside the weights in the repository, not package data
# (no code reads it, so pyproject.toml leaves it out of the wheel).
METRICS = Path(__file__).parents[2] / "services" / "gesture_nets" / "deixis_gesture_nets" / "weights" / "metrics.json"


@pytest.fixture(scope="module")
def pointer() -> Pointer:
    return Pointer.load()


def test_shipped_weights_carry_their_config_and_metrics(pointer) -> None:
    assert METRICS.is_file() and (WEIGHTS_DIR / "pointer.json").is_file()
    assert {"train", "dataset", "thresholds"} <= set(pointer.meta)
    assert pointer.thresholds.edge_min_strength > 0 and pointer.thresholds.flow_min_strength > 0


def test_shipped_weights_match_todays_feature_settings(pointer) -> None:
    assert feature_drift(pointer.meta) == {}, "features changed: retrain (deixis gestures make-dataset, train)"


def test_shipped_edge_net_meets_a_floor_on_held_out_hold_frames(pointer, small_set) -> None:
    frames, _ = small_set
    hold = frames.is_phase("hold") & frames.pointing
    angle, _ = pointer.edge_readout(frames.edges[hold])
    s = summary(angle, frames.angle_rad[hold])
    assert s["median_deg"] < 15.0 and s["mean_deg"] < 22.0 and s["side_pct"] > 75.0, s


def test_shipped_flow_net_points_while_moving_and_stays_low_at_rest(pointer, small_set) -> None:
    frames, _ = small_set
    moving = frames.is_phase("transport") & frames.pointing & frames.flow_valid & (frames.motion_px >= 2.0)
    angle, strength = pointer.flow_readout(frames.flow[moving])
    s = summary(angle, frames.angle_rad[moving])
    assert s["median_deg"] < 25.0, s
    rest = frames.is_phase("rest", "none") & frames.flow_valid
    _, rest_strength = pointer.flow_readout(frames.flow[rest])
    assert rest_strength.mean() < 0.5 * strength.mean()


def test_frames_without_a_hand_give_no_pointing(pointer, small_set) -> None:
    frames, _ = small_set
    nobody = np.flatnonzero(frames.is_phase("none"))
    assert len(nobody) > 0
    said = [pointer.estimate(frames.edges[i], frames.flow[i] if frames.flow_valid[i] else None) for i in nobody]
    assert np.mean([e["gesture"] for e in said]) <= 0.1
    assert all(e["edge_angle_rad"] is None for e in said if not e["gesture"])


# The goal is <= 5 % on each kind; the floor allows for a small sample (32-64 frames a kind).
# poised: see docs/results/gesture-nets.md
FALSE_GESTURE_FLOOR_PCT = {"nobody": 10.0, "rest": 10.0, "saccade": 10.0, "ball": 10.0}


def _said_pct(pointer: Pointer, frames, min_frames: int) -> dict[str, float]:
    said_pct = {}
    kinds = frames.negative_kinds()
    for kind in FALSE_GESTURE_FLOOR_PCT:
        idx = np.flatnonzero(kinds[kind])
        assert len(idx) >= min_frames, (kind, len(idx))
        said = [pointer.estimate(frames.edges[i], frames.flow[i] if frames.flow_valid[i] else None) for i in idx]
        said_pct[kind] = 100.0 * np.mean([e["gesture"] for e in said])
    return said_pct


def test_shipped_weights_stay_quiet_on_generated_negatives(pointer, negative_set) -> None:
    """Nobody there, the hand at rest, the eyes turned away by a saccade, the ball fixated: "no gesture", on 3
    clips of each kind (8 frames each: one clip read as a gesture breaks the floor)."""
    said_pct = _said_pct(pointer, negative_set, min_frames=20)
    assert all(said_pct[k] <= bound for k, bound in FALSE_GESTURE_FLOOR_PCT.items()), said_pct


@pytest.mark.slow
def test_shipped_weights_stay_quiet_on_generated_negatives_full_size(pointer, negative_set_full) -> None:
    """The same on 8-16 clips of each kind, 32-64 frames: the rate floor."""
    said_pct = _said_pct(pointer, negative_set_full, min_frames=30)
    assert all(said_pct[k] <= bound for k, bound in FALSE_GESTURE_FLOOR_PCT.items()), said_pct


def test_estimate_rejects_bad_features(pointer) -> None:
    with pytest.raises(ValueError, match="196"):
        pointer.estimate(np.zeros(195), None)
    with pytest.raises(ValueError, match="finite"):
        pointer.estimate(np.full(196, np.nan), None)
