"""A 2-D model's pipeline trials beside the field model alone on the same trials, and where each aimed.

Why its own pairing: the paper model's pairing (paired.py) replays each trial's recorded inputs, and a 2-D
model records none (the recorded form is the 1-D one; retina_driver.py). What is left, and enough to say
whether the bus and the front end change anything, is the field model run alone (`deixis fields simulate`'s
engine) on the scenario's protocol with the scene's own places put in: the ball where the pipeline's first
frame saw it (its pixel, in degrees from the line of sight), the rays in the pointed image direction. Trial k
of both integrates the noise `default_rng([seed, k])`, so a difference within a pair is the front end's, not
sampling.

Where each trial aimed: a 2-D command carries its target (SaccadeCommand.target_deg), so the landing error
(SceneTruth's gaze to the ball once the eyes settled) splits into the model's aim (target to ball, on the
command's frame) and robot_sim's execution (the landing against the aim). The field model's landing error is
its target's distance from the ball in degrees of azimuth and elevation (the pipeline's is the angle between
gaze and ball in 3-D: the two agree to a few hundredths of a degree at these eccentricities).
"""

from __future__ import annotations

import copy
import math
from typing import TYPE_CHECKING, Any

from deixis_fields.summary import onset_summary, paired_difference

from .stats import describe

if TYPE_CHECKING:
    from .observer import TrialRecord

RAY_INPUTS = ("edge", "flow")


def is_2d(model: str) -> bool:
    """Whether the fields model `model` (a shipped name or a file) has a 2-D space (a `samples_y`)."""
    from deixis_fields.spec import ModelSpec, SpecError

    try:
        return bool(ModelSpec.load(model).data["space"].get("samples_y"))
    except (SpecError, OSError):
        return False


def ball_deg(trial: TrialRecord) -> tuple[float, float] | None:
    """The ball where the trial's first frame saw it (eyes straight ahead): degrees from the line of sight."""
    from deixis_fields.retina_driver import ImageGeometry

    if not trial.truths:
        return None
    return ImageGeometry().degrees(trial.truths[min(trial.truths)].ball_px)


def aim_errors(trial: TrialRecord) -> dict[str, Any]:
    """The first saccade's target against the ball on the command's frame (the model's aim, degrees), and the
    landing against that target (robot_sim's execution: landed minus aimed, where both are known)."""
    from deixis_fields.retina_driver import ImageGeometry

    from . import scoring

    first = trial.first_saccade()
    rows = scoring.saccades(trial)
    truth = trial.truths.get(first.stamp.seq) if first is not None else None
    if first is None or first.target_deg is None or truth is None:
        return {"aim_error_deg": None, "landed_minus_aimed_deg": None}
    b = ImageGeometry().degrees(truth.ball_px)
    aim = math.hypot(first.target_deg[0] - b[0], first.target_deg[1] - b[1])
    landed = rows[0]["landing_error_deg"] if rows else None
    return {"aim_error_deg": aim, "target_deg": list(first.target_deg), "ball_deg": list(b),
            "landed_minus_aimed_deg": None if landed is None else landed - aim}


def scene_protocols(model: str, scenario: str, ball: tuple[float, float], pointed: float | None) -> Any:
    """The model's protocol file with the scenario's object at `ball` (degrees) and its rays in the direction
    `pointed` (an image angle; None: as the file has them)."""
    from deixis_fields.spec import ProtocolSpec

    base = ProtocolSpec.load(model)
    data = copy.deepcopy(base.data)
    for s in data["protocols"][scenario]["stimuli"]:
        if s.get("input") == "object":
            s["position"], s["y"] = float(ball[0]), float(ball[1])
        elif s.get("input") in RAY_INPUTS and pointed is not None:
            s["direction"] = float(pointed)
    return ProtocolSpec(data, f"{base.source} (the scene's places)", dict(base.params))


def compare(model: str, scenario: str, trials: list[TrialRecord], rows: list[dict[str, Any]], seed: int,
            window: int, settings: dict[str, Any] | None = None) -> dict[str, Any]:
    """The field model alone on the same trials (the module docstring): its onsets and landing errors beside the
    pipeline's, the paired onset difference with its sign-test CI, and every trial's pair."""
    from deixis_fields.spec import ModelSpec, ProtocolSpec, SpecError
    from deixis_fields.trial import TrialSetup, run_condition

    from .scoring import pointed_angle

    if not trials:
        return {"paired": False, "why": "no trial ran"}
    try:
        if scenario not in ProtocolSpec.load(model).names:
            return {"paired": False, "why": f"the {model} protocols have no condition {scenario!r}"}
    except (SpecError, OSError) as e:
        return {"paired": False, "why": f"no protocol file for {model}: {e}"}
    ball = ball_deg(trials[0])
    if ball is None:
        return {"paired": False, "why": "no frame of the scene"}
    pointed = pointed_angle(trials[0])
    spec = ModelSpec.load(model, variant=(settings or {}).get("variant"))
    protocols = scene_protocols(model, scenario, ball, pointed)
    idx = [t.index for t in trials]
    res = run_condition(TrialSetup(spec, protocols, seed), scenario, max(idx) + 1, t_max=window)
    model_onsets = [int(res.onset[k]) if res.onset[k] >= 0 else None for k in idx]
    land_y = res.landing_y if res.landing_y is not None else [math.nan] * len(res.landing)
    model_err = [math.hypot(res.landing[k] - ball[0], land_y[k] - ball[1]) if res.onset[k] >= 0 else None
                 for k in idx]
    pipe = [r["onset_step"] for r in rows]
    return {
        "paired": True, "model": model, "protocol": scenario, "seed": seed, "window": window,
        "ball_deg": list(ball), "pointed_angle_rad": pointed, "noise_method": res.noise_method,
        "onset": {"pipeline": onset_summary(pipe, window), "model": onset_summary(model_onsets, window)},
        "difference": paired_difference(pipe, model_onsets, window),
        "landing_error_deg": {"pipeline": describe([r["landing_error_deg"] for r in rows]),
                              "pipeline_aim": describe([r.get("aim_error_deg") for r in rows]),
                              "model": describe(model_err)},
        "per_trial": [{"trial": k, "pipeline": p, "model": m, "model_landing_error_deg": e}
                      for k, p, m, e in zip(idx, pipe, model_onsets, model_err, strict=True)],
    }


def figure_2d(model: str, scenario: str, trial: TrialRecord, path: Any, seed: int,
              settings: dict[str, Any] | None = None) -> Any:
    """The shown trial's fields as azimuth x elevation images (deixis_fields.figure.plot_retina), from the field
    model alone on that trial's noise with the scene's places. Why not the pipeline's own: over the bus a 2-D
    model publishes each field's maximum over elevation (the 1-D activation message); the model alone on the
    same trial is the pipeline's trial with ideal inputs (the object scenario's onsets agree to a step or two)."""
    from deixis_fields.figure import plot_retina, record_retina_trial
    from deixis_fields.spec import ModelSpec

    from .scoring import pointed_angle

    ball = ball_deg(trial)
    if ball is None:
        return None
    spec = ModelSpec.load(model, variant=(settings or {}).get("variant"))
    protocols = scene_protocols(model, scenario, ball, pointed_angle(trial))
    hist = record_retina_trial(spec, protocols, scenario, seed, trial.index)
    first = trial.first_saccade()
    piped = (f"the pipeline's first saccade at step {first.onset_step} to ({first.target_deg[0]:.1f}, "
             f"{first.target_deg[1]:.1f}) deg" if first is not None and first.target_deg is not None
             else "the pipeline made no saccade")
    alone = (f"alone: step {hist.onset} to ({hist.target[0]:.1f}, {hist.target[1]:.1f}) deg" if hist.onset > 0
             else "alone: no saccade")
    title = (f"{scenario}, trial {trial.index}: the field model alone on this trial's noise, the ball at "
             f"({ball[0]:.1f}, {ball[1]:.1f}) deg as the pipeline saw it\n{piped}; {alone}")
    return plot_retina(hist, path, title)
