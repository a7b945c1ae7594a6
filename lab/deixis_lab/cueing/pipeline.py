"""The pointing-cueing task through the whole pipeline, beside the field model's own table.

Why this shape: the field model's `deixis fields cueing` feeds the fields idealised inputs (an edge and a flow
Gaussian at the cued angle, the fixation drive, the object at the target's onset). Here the same task is
rendered (robot_sim's `cueing` scenario: a fixation mark at the hand, a cue of each kind, the target ball at
onset + SOA), and perception, features and the gesture networks must find what the protocols assume, so the
table says what the robot's front end makes of a static hand or a hand moving against its finger.

Each cell is run as the field model runs it: half of its trials cued left (-5pi/6), half mirrored (cued right),
the fields seeded 2·seed on the left and 2·seed + 1 on the right, so pipeline trial k of a side integrates the
very noise of the field model's trial k there, and a cue's congruent and incongruent cells are paired trial by
trial (common random numbers). Latency = the first saccade's onset (the reset node's, in model steps) minus the
target's onset step: the first frame showing the ball is frame k, its inputs act from step round(1000 k/fps) + 1
(the fields' driver), 601 for SOA 100 ms as in the protocols. A first saccade goes to the target when the
robot looked at it: the pipeline's winner rule (scoring.py: the commanded angle within 20 degrees of the ball's,
which motor control then snaps onto, so the eyes land on the ball), where the field model, with no eyes, asks
for its landing within 0.2 rad (11.5 degrees): the fields' own landings scatter about 0.2 rad around a ball the
robot's eyes do reach. One before the target came is an anticipation. A trial lasts the protocols' 2 s after
the target (ended 0.4 s after its first saccade). The cells, effects and table are the field model's own code
(deixis_lab.cueing.study).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from deixis_experiment.runner import Run
from deixis_lab.cueing.study import (
    KINDS,
    MIRRORED,
    SOAS,
    CueCell,
    CueEffect,
    _cell,
    _effect,
    protocol_name,
)
from deixis_proto import POINTING, PointingEstimate
from deixis_robot_sim.cue import FIXATION_OBJECT, mirror, motion_angle

LEFT = -5 * math.pi / 6
CUE_ONSET_S = 0.5  # the cueing scenario's onset_s: 500 ms of fixation
LOOK_S = 2.0  # how long after the target a trial may run, as the protocols' t_max (a first saccade ends it sooner)
FPS = 30.0
PERCEPTION = {"objects": f"ball:h100-130:s120-255:v40-255,{FIXATION_OBJECT}"}
# The fields run the cueing model (models/cueing.toml: sub-threshold edge and flow inputs, a memory trace over
# the pointing field), the one fitted to this task, on the paper's live protocol file (its background: the
# gaze-change drive every live trial holds; the cueing protocols are the field model's idealised inputs).
MODEL = "cueing"
FIELDS = {"model": MODEL, "protocol_file": "paper"}


@dataclass(frozen=True)
class Condition:
    """One protocol as a scene: cue kind, SOA (ms), congruence (None for no cue) and the cued side."""

    kind: str
    soa: int
    congruent: bool | None
    right: bool

    @property
    def cued_rad(self) -> float:
        return mirror(LEFT) if self.right else LEFT

    @property
    def ball_rad(self) -> float:
        return self.cued_rad if self.congruent in (True, None) else mirror(self.cued_rad)

    @property
    def name(self) -> str:
        """The field model's protocol name, `~right` for the mirror image."""
        return protocol_name(self.kind, self.soa, bool(self.congruent) or self.kind == "none") + (
            MIRRORED if self.right else "")


def conditions(kinds: tuple[str, ...] = KINDS, soas: tuple[int, ...] = SOAS) -> list[Condition]:
    """Every cell's left and mirrored condition, in the field model's table order."""
    return [Condition(kind, soa, congruent, right) for kind in kinds for soa in soas
            for congruent in ((None,) if kind == "none" else (True, False)) for right in (False, True)]


def target_step(soa: int, fps: float = FPS, onset_s: float = CUE_ONSET_S) -> int:
    """The model step from which the target drives the fields: after the first frame that shows it."""
    k = math.ceil((onset_s + soa / 1000.0) * fps - 1e-6)
    return round(1000.0 * k / fps) + 1


def robot_settings(c: Condition, trials: int, settle_s: float, fps: float = FPS) -> dict[str, Any]:
    """robot_sim's settings for one condition: the `cueing` scenario with its cue, sides and timing."""
    return {"scenario": "cueing", "clock": "lockstep", "trials": trials, "seed": 0, "frame_rate_hz": fps, "cue": c.kind,
            "soa_s": c.soa / 1000.0, "onset_s": CUE_ONSET_S, "pointed_angle_rad": c.cued_rad,
            "ball_angle_rad": c.ball_rad, "duration_s": CUE_ONSET_S + c.soa / 1000.0 + LOOK_S,
            "end_after_saccade_s": settle_s}


def score(rows: list[dict[str, Any]], trials: int, t_target: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per trial index: latency to the target (NaN: none), a first saccade after / before the target came.

    `rows`: the runner's per-trial summaries (onset_step and winner of the first saccade). A trial the pipeline
    lost (no frames seen) counts as one without a saccade."""
    lat, after, before = np.full(trials, np.nan), np.zeros(trials, bool), np.zeros(trials, bool)
    for r in rows:
        k, onset = r["trial"], r.get("onset_step")
        if onset is None or not 0 <= k < trials:
            continue
        after[k], before[k] = onset >= t_target, onset < t_target
        if after[k] and r.get("winner") == "ball":
            lat[k] = onset - t_target
    return lat, after, before


Scored = dict[Condition, tuple[np.ndarray, np.ndarray, np.ndarray]]


def tabulate(scored: Scored) -> tuple[list[CueCell], list[CueEffect]]:
    """The field model's cells and paired effects from the pipeline's trials (left, then mirrored)."""
    cells, effects = [], []
    keys = list(dict.fromkeys((c.kind, c.soa) for c in scored))
    for kind, soa in keys:
        lats = {}
        for congruent in ((None,) if kind == "none" else (True, False)):
            parts = [scored[c] for c in scored if (c.kind, c.soa, c.congruent) == (kind, soa, congruent)]
            lat, after, before = (np.concatenate([p[i] for p in parts]) for i in range(3))
            lats[congruent] = lat
            cells.append(_cell(kind, soa, congruent, lat, after, before))
        if kind != "none":
            effects.append(_effect(kind, soa, lats[True], lats[False]))
    return cells, effects


class Readout:
    """What the gesture networks said on each frame of the condition running now (the pipeline's own cue)."""

    def __init__(self) -> None:
        self.frames: dict[tuple[int, int], PointingEstimate] = {}

    def add(self, msg: PointingEstimate) -> None:
        self.frames[(msg.stamp.trial, msg.stamp.seq)] = msg

    def summary(self, c: Condition) -> dict[str, Any]:
        """Per window (before the cue, during it): frames, the share with an edge / flow angle, and the share of
        those on the cued side (edge) and on the side the hand travels to (flow)."""
        moving = motion_angle(c.kind, c.cued_rad)
        out: dict[str, Any] = {}
        for window, lo, hi in (("fixation", 0.0, CUE_ONSET_S), ("cue", CUE_ONSET_S, CUE_ONSET_S + c.soa / 1000)):
            got = [m for m in self.frames.values() if lo - 1e-6 <= m.stamp.sim_time_s < hi - 1e-6]
            edge = [m.edge_angle_rad for m in got if m.edge_angle_rad is not None]
            flow = [m.flow_angle_rad for m in got if m.flow_angle_rad is not None]
            out[window] = {"frames": len(got), "edge": len(edge), "flow": len(flow),
                           "edge_on_cued_side": sum(_side(a) == _side(c.cued_rad) for a in edge),
                           "flow_on_motion_side": sum(moving is not None and _side(a) == _side(moving)
                                                      for a in flow)}
        return out


def _side(a: float) -> bool:
    return a < -math.pi / 2


# The protocols script the fixation and gaze-change drives (fixation on until the target comes, then gone with
# the hand; I_g tonic) and the pipeline is compared with them trial by trial; fields' rules 5 and 6 (a moving
# hand withdraws fixation, a point at the fixated object lowers I_g) would let the cue change the drives the
# protocols hold fixed, so the comparison would no longer be of the same task.
SCRIPTED_FIXATION = {"motion_disengages": False, "point_engages": False}


def run_task(run: Run, trials: int, seed: int, kinds: tuple[str, ...] = KINDS, soas: tuple[int, ...] = SOAS,
             progress: Any = None) -> tuple[Scored, list[dict[str, Any]]]:
    """Every condition in lock-step through the pipeline: `trials` a cell, (trials + 1) // 2 of them cued left."""
    scored: Scored = {}
    details = []
    readout = Readout()
    run.bus.subscribe(POINTING, readout.add)
    for c in conditions(kinds, soas):
        n = trials // 2 if c.right else (trials + 1) // 2
        if not n:
            continue
        t_target = target_step(c.soa)
        readout.frames.clear()
        result = run.scenario(c.name.replace("~", "_"), robot_sim=robot_settings(c, n, run.cfg.settle_s),
                              fields={"seed": 2 * seed + int(c.right), **SCRIPTED_FIXATION})
        scored[c] = score(result["per_trial"], n, t_target)
        details.append({"condition": c.name, "kind": c.kind, "soa_ms": c.soa, "congruent": c.congruent,
                        "cued_rad": c.cued_rad, "ball_rad": c.ball_rad, "target_step": t_target,
                        "trials": n, "wall_s": result["wall_s"], "gesture_nets": readout.summary(c),
                        "per_trial": [{k: r.get(k) for k in ("trial", "onset_step", "angle_rad", "winner",
                                                                      "frames")}
                                      for r in result["per_trial"]]})
        if progress is not None:
            progress(c, scored[c])
    return scored, details


def field_model(trials: int, seed: int, age: str | None, kinds: tuple[str, ...] = KINDS,
                soas: tuple[int, ...] = SOAS, model_name: str = MODEL) -> tuple[list[CueCell], list[CueEffect]]:
    """The field model's own table for the same cells, trials and seeds (its protocols, idealised inputs)."""
    from deixis_fields.spec import ModelSpec, ProtocolSpec
    from deixis_lab.cueing.study import run_cueing

    model = ModelSpec.load(model_name, variant=age or None)
    return run_cueing(model, ProtocolSpec.load("cueing"), trials, seed, kinds=kinds, soas=soas)


def readout_table(details: list[dict[str, Any]]) -> str:
    """Per cue kind and SOA, over its conditions: what the gesture networks said, before and during the cue."""
    rows = [f"{'cue':<8} {'SOA':>4}  {'fixation frames: edge / flow read':>34}  {'cue frames':>10}  "
            f"{'edge read (on the cued side)':>28}  {'flow read (on the side moved to)':>32}"]
    keys = list(dict.fromkeys((d["kind"], d["soa_ms"]) for d in details))
    for kind, soa in keys:
        got = [d["gesture_nets"] for d in details if (d["kind"], d["soa_ms"]) == (kind, soa)]
        fix = {k: sum(g["fixation"][k] for g in got) for k in ("frames", "edge", "flow")}
        cue = {k: sum(g["cue"][k] for g in got) for k in got[0]["cue"]}
        n = max(cue["frames"], 1)
        rows.append(f"{kind:<8} {soa:>4}  {fix['edge']:>14} / {fix['flow']:<3} of {fix['frames']:<12}  "
                    f"{cue['frames']:>10}  {100 * cue['edge'] / n:>14.0f} % ({cue['edge_on_cued_side']:>3} of "
                    f"{cue['edge']:>3})  {100 * cue['flow'] / n:>18.0f} % ({cue['flow_on_motion_side']:>3} of "
                    f"{cue['flow']:>3})")
    return "\n".join(rows)
