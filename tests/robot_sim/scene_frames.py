"""Every frame of a set of scenes, recorded: the person's and the objects' mocap poses and SceneTruth.

Why: the scene model is rebuilt from a bag of flat fields into objects and a timeline of segments; this records
what the scenes did before, frame by frame, so that the test (test_scene_frames.py) can hold the new model to the
same hand pose, object places and truth at every frame. `python tests/robot_sim/scene_frames.py` writes
data/scene_frames.npz; run it only to record a deliberate change of the scenes.
"""

from __future__ import annotations

import math
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

DATA = Path(__file__).with_name("data") / "scene_frames.npz"
BODIES = ("torso", "point_upper", "point_fore", "point_hand", "idle_upper", "idle_fore", "idle_hand", "ball", "ball2",
          "fixmark", "clutter0", "clutter1", "clutter2")
NUMBERS = ("ball_angle_rad", "pointed_angle_rad", "gaze_to_ball_deg", "gaze_to_pointed_deg")
PAIRS = ("ball_px", "fingertip_px")
WORDS = ("phase", "pointed_object")
FPS = 30.0


def _shipped(name: str, **over: Any) -> Callable[[], Any]:
    def make() -> Any:
        from deixis_robot_sim.scenario import load_scenario

        return load_scenario(name, **over)
    return make


def _config(**settings: Any) -> Callable[[], Any]:
    def make() -> Any:
        from deixis_robot_sim.service import RobotSimConfig

        return RobotSimConfig(**settings).load()
    return make


def _varied(name: str, trial: int) -> Callable[[], Any]:
    def make() -> Any:
        from deixis_robot_sim.scenario import load_scenario
        from deixis_robot_sim.variation import vary

        return vary(load_scenario(name), 0, trial)
    return make


def _file(name: str) -> Callable[[], Any]:
    def make() -> Any:
        from deixis_robot_sim.scenario import load_scenario

        return load_scenario(Path(__file__).with_name("scenes") / f"{name}.toml")
    return make


def _table_reach() -> Any:
    from deixis_robot_sim.scenario import load_scenario, pointing

    paper = load_scenario("congruent")
    return pointing(reach_from="table", onset_s=0.2, transport_s=0.5, name="congruent", actor=paper.actor,
                    reach_px=paper.reach_px)


def _held_open() -> Any:
    """A sampled gesture that retracts, made to hold to the end (as the gesture lab's eye clips do)."""
    from deixis_gesture_lab.randomize import sample_actor, sample_gesture

    rng = np.random.default_rng(0)
    scn = sample_gesture(rng, sample_actor(rng, "h"), "plain", kind="point")
    assert scn.hold_s is not None
    return scn.replace(hold_s=None, duration_s=round(scn.duration_s + 0.5, 4), ball_visible=True)


def _sampled(seed: int, kind: str) -> Callable[[], Any]:
    def make() -> Any:
        from deixis_gesture_lab.randomize import sample_actor, sample_gesture

        rng = np.random.default_rng(seed)
        return sample_gesture(rng, sample_actor(rng, f"a{seed}"), "checker", kind=kind)
    return make


CASES: dict[str, Callable[[], Any]] = {
    **{name: _shipped(name) for name in ("object", "congruent", "incongruent", "two_objects", "cueing")},
    **{f"cueing-{kind}": _config(scenario="cueing", cue=kind, soa_s=0.3) for kind in
       ("none", "dynamic", "static", "motion", "against")},
    "cueing-right": _config(scenario="cueing", cue="against", soa_s=0.1, onset_s=0.4, pointed_angle_rad=-0.6,
                            ball_angle_rad=-0.5, duration_s=1.5),
    "congruent-hold": _config(scenario="congruent", hold_s=0.5, onset_s=0.2, transport_s=0.4, duration_s=2.0),
    "congruent-pointed": _config(scenario="congruent", pointed_angle_rad=-0.7, ball_angle_rad=-2.5),
    "incongruent-pointed": _config(scenario="incongruent", pointed_angle_rad=-1.0, ball_distance_px=70.0),
    "object-pointed": _config(scenario="object", pointed_angle_rad=-1.2, duration_s=1.2),
    "two_objects-pointed": _config(scenario="two_objects", pointed_angle_rad=-2.8),
    **{f"{name}-varied": _varied(name, 3) for name in ("object", "congruent", "incongruent", "two_objects", "cueing")},
    "two_objects_turn": _file("two_objects_turn"),  # recorded as two_objects with switch_from = "hold" at 1.5 s
    "congruent-table": _table_reach,  # recorded as congruent with reach_from = "table"
    "sampled-held-open": _held_open,  # recorded with dataclasses.replace(scn, hold_s=None, ...)
    **{f"sampled-{seed}-{kind}": _sampled(seed, kind) for seed, kind in
       ((1, "point"), (2, "point"), (3, "point"), (4, "point"), (5, "rest"), (6, "none"))},
}


def record(scenario: Any) -> dict[str, np.ndarray]:
    """Every frame of one trial at 30 fps (no saccade): mocap poses, truth numbers and words."""
    from deixis_robot_sim.simulation import Simulation

    sim = Simulation(scenario)
    ids = [int(sim.model.body(b).mocapid[0]) for b in BODIES]
    n = max(1, math.floor(sim.scenario.duration_s * FPS + 1e-9) + 1)
    poses, numbers, words = [], [], []
    for k in range(n):
        if k:
            sim.advance(1.0 / FPS)
        poses.append(np.concatenate([sim.data.mocap_pos[ids], sim.data.mocap_quat[ids]], axis=1))
        t = sim.truth()
        row = [math.nan if t[x] is None else float(t[x]) for x in NUMBERS]
        for x in PAIRS:
            row += [math.nan, math.nan] if t[x] is None else [float(v) for v in t[x]]
        numbers.append(row)
        words.append([str(t[x]) for x in WORDS])
    return {"poses": np.asarray(poses), "numbers": np.asarray(numbers), "words": np.asarray(words)}


def main() -> None:
    out: dict[str, np.ndarray] = {}
    for name, make in CASES.items():
        for key, value in record(make()).items():
            out[f"{name}/{key}"] = value
    DATA.parent.mkdir(exist_ok=True)
    np.savez_compressed(DATA, **out)
    sys.stderr.write(f"{DATA}: {len(CASES)} scenes, {DATA.stat().st_size} bytes\n")


if __name__ == "__main__":
    main()
