"""The paper's own gestures through the front end, frame by frame: what the edge net reads on them.

Why this measure: held-out actors from the randomised generator say how well a net reads gestures in general;
the pipeline integrates only the paper's scenarios (a congruent point at the ball, -120 deg, an incongruent one
at -30 deg), and a bias there moves the fields' input, hence the saccade's onset, in every trial. Each scenario
is rendered as robot_sim runs a trial (frame n at t = n / fps from a reset with the trial's seed, the eyes
ahead, no saccade), through the features core (`Recorder`, the live service's functions) and each set of
weights. With `varied` > 0 the scenario is also rendered as `deixis experiment --vary-scene` shows trials
0..varied-1 of `seed` (robot_sim's `variation.vary`), so the figure is not one scene's accident.

Two truths per frame: the label the nets are taught (`label`: the image angle from the fingertip to the pointed
target, robot_sim's truth) and what the fields are given to compare with the ball (`place`: the pointed place's
angle around the image centre, the scenario's ball angle for a point at the ball, its `pointed_angle_rad`
else). Signed errors are wrap(read - truth) in degrees: positive is counter-clockwise (for the congruent point
at -120 deg, a positive error lies toward -90, the image's vertical).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from deixis_gesture_nets.pointer import Pointer
from deixis_gesture_nets.tuning import to_lower_half, wrap

from .frames import PHASE_CODE, Frames
from .recorder import Recorder

PAPER_POINTING = ("congruent", "incongruent")


def render_trial(scenario: Any, seed: int, fps: float = 30.0, duration_s: float | None = None,
                 width: int = 320, height: int = 240) -> tuple[Frames, float | None]:
    """Every frame of one trial of `scenario` (a Scenario) as robot_sim renders it, and the pointed place's
    angle around the image centre (None without a pointing target)."""
    from deixis_robot_sim.simulation import Simulation  # its package sets MUJOCO_GL, before mujoco loads

    sim = Simulation(scenario, width=width, height=height, seed=seed)
    n_frames = max(1, round((duration_s or scenario.duration_s) * fps))
    rec = Recorder()
    try:
        for n in range(n_frames):
            if n:
                sim.advance(1.0 / fps)
            rec.see(sim, n, keep=True)
        place = _place(sim)
    finally:
        sim.close()
    return rec.frames(0, 0, -1), place


def _place(sim: Any) -> float | None:
    """The pointed place's image angle around the centre: the ball for a point at it, else the scenario's."""
    scn = sim.scenario
    if scn.gesture != "point":
        return None
    if scn.target == "ball":
        return float(sim.truth()["ball_angle_rad"])
    return None if scn.pointed_angle_rad is None else float(scn.pointed_angle_rad)


def _stats(signed_deg: np.ndarray) -> dict[str, Any]:
    e = np.asarray(signed_deg, dtype=np.float64)
    e = e[np.isfinite(e)]
    if not len(e):
        return {"n": 0}
    a = np.abs(e)
    return {"n": len(e), "median_abs_deg": float(np.median(a)), "mean_abs_deg": float(np.mean(a)),
            "median_signed_deg": float(np.median(e)), "mean_signed_deg": float(np.mean(e)),
            "max_abs_deg": float(np.max(a)), "within_5_deg_pct": float(100.0 * np.mean(a <= 5.0))}


def score_trial(pointer: Pointer, frames: Frames, place: float | None) -> dict[str, Any]:
    """Per frame: phase, truths, the edge net's raw read-out, what the service would send, and the errors."""
    angle, strength = pointer.edge_readout(frames.edges)
    said = strength >= pointer.thresholds.edge_min_strength
    sent = np.where(said, to_lower_half(angle), np.nan)
    label = frames.angle_rad.astype(np.float64)
    err_label = np.degrees(wrap(angle - label))
    err_place = np.degrees(wrap(angle - place)) if place is not None else np.full(len(frames), np.nan)
    phases = {v: k for k, v in PHASE_CODE.items()}
    rows = [{"frame": i, "phase": phases[int(frames.phase[i])], "label_rad": _f(label[i]),
             "edge_rad": _f(angle[i]), "edge_strength": _f(strength[i]), "said": bool(said[i]),
             "sent_rad": _f(sent[i]), "error_label_deg": _f(err_label[i]), "error_place_deg": _f(err_place[i])}
            for i in range(len(frames))]
    out: dict[str, Any] = {"place_rad": place, "frames": rows}
    for phase in ("transport", "hold"):
        on = frames.is_phase(phase) & np.isfinite(label)
        out[phase] = {"frames": int(on.sum()), "said": int((on & said).sum()),
                      "vs_label": _stats(err_label[on]), "vs_place": _stats(err_place[on]),
                      "said_vs_place": _stats(err_place[on & said])}
    return out


def _f(x: float) -> float | None:
    return None if not math.isfinite(float(x)) else float(x)


def paper_gestures(weights: dict[str, Pointer], scenarios: tuple[str, ...] = PAPER_POINTING, seed: int = 0,
                   varied: int = 0, level: float = 1.0, fps: float = 30.0,
                   duration_s: float | None = None) -> dict[str, Any]:
    """Each scenario's trial `seed` (and, with `varied`, trials 0..varied-1 of `seed` with the scene varied),
    rendered once and read by every named set of weights: per-frame rows and per-phase error figures."""
    from deixis_robot_sim.scenario import load_scenario
    from deixis_robot_sim.variation import vary

    out: dict[str, Any] = {"seed": seed, "fps": fps, "varied": varied, "level": level, "scenarios": {}}
    for name in scenarios:
        base = load_scenario(name)
        scenes = [("same", 0, base)] + [("varied", k, vary(base, seed, k, level)) for k in range(varied)]
        per: dict[str, Any] = {w: {"same": None, "varied": []} for w in weights}
        for kind, k, scn in scenes:
            frames, place = render_trial(scn, seed + k, fps, duration_s)
            for w, pointer in weights.items():
                scored = {"trial": k, **score_trial(pointer, frames, place)}
                if kind == "same":
                    per[w]["same"] = scored
                else:
                    per[w]["varied"].append(scored)
        for w in weights:
            if per[w]["varied"]:
                per[w]["varied_pooled"] = _pooled(per[w]["varied"])
        out["scenarios"][name] = per
    return out


def _pooled(trials: list[dict[str, Any]]) -> dict[str, Any]:
    """Per phase, every varied trial's frames together; and each trial's hold median signed error."""
    out: dict[str, Any] = {}
    for phase in ("transport", "hold"):
        rows = [r for t in trials for r in t["frames"] if r["phase"] == phase and r["label_rad"] is not None]
        lab = np.array([r["error_label_deg"] for r in rows], dtype=float)
        pla = np.array([np.nan if r["error_place_deg"] is None else r["error_place_deg"] for r in rows], dtype=float)
        said = np.array([r["said"] for r in rows], dtype=bool)
        out[phase] = {"frames": len(rows), "said": int(said.sum()), "vs_label": _stats(lab),
                      "vs_place": _stats(pla), "said_vs_place": _stats(pla[said] if len(rows) else pla)}
    out["hold_median_signed_place_deg_per_trial"] = [t["hold"]["vs_place"].get("median_signed_deg") for t in trials]
    return out
