"""The pipeline against the field model on the same trials, and which stage of the front end explains the gap.

Why paired: pipeline trial k integrates the noise of engine trial k (`default_rng([seed, k])`: the fields
service resets its live trial with each stamp's trial id), so the field model's trial k is the pipeline's trial
k with the protocol's ideal inputs in place of what the front end said. Set beside 300 *other* model trials, a
50-trial pipeline median differs by sampling alone (its medians over 50-trial blocks span about ±17 %); the
difference within each pair has none of that noise, and its median with a sign-test interval says whether the
front end moves the saccade.

Which stage: each trial's recorded inputs (what the fields service integrated, record.py) are replayed through
the engine alone with the same seed and trial, once with the object's angle set to the truth (the scene's ball
angle) and once with every angle set to it (ball; pointing: the scene's pointed angle). Per trial k:

- P: the pipeline's onset (its record replays to the same step: replay_check);
- O: the record with the object's angle true;
- T: the record with every angle true: only the front end's timing and strengths are left (when each estimate
  arrives, for how long, one frame of 33 steps at a time, and when the networks say nothing);
- M: the field model on the protocol (`deixis fields simulate`: the true angles, from the protocol's steps).

so P − M = (P − O) perception's angle + (O − T) the gesture networks' angles + (T − M) the front end's timing.
The component with the largest median is named as the one that explains the difference.

Where the recorded inputs allow: a record holds the scene as the pipeline saw it up to its first saccade; after
it the eyes moved and every input is of another view. A counterfactual that has not saccaded by then runs on
with the last inputs before the saccade held (the flow estimate off), which is the scene's own continuation only
where the scene had stopped changing (the hand holding, or no hand); where the pipeline saccaded while the hand
still moved, that trial's counterfactual is not known and is left out of that component (`not_replayable`).

Every onset is censored at the one window (runner.window_steps) for the pipeline, the replays and the model.
"""

from __future__ import annotations

import logging
import math
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from deixis_fields.summary import onset_summary, paired_difference, percentile_of

from .paper import PAPER_ONSET_STEP

if TYPE_CHECKING:
    from .observer import TrialRecord

log = logging.getLogger("deixis.experiment")
MOVING_PHASES = ("transport", "retract")
ANGLE_TOL_RAD = 0.01  # rad (0.6°): the protocol's places and the scene's agree to this, or the pairing says not
COMPONENTS = {
    "perception_angle": ("pipeline", "object_true", "perception's object angle (P - O)"),
    "gesture_angles": ("object_true", "all_true", "the gesture networks' pointing angles (O - T)"),
    "front_end_timing": ("all_true", "model", "the front end's timing and strengths: when each estimate arrives, "
                                              "for how long, and its silences (T - M)"),
}


def still_from_step(trial: TrialRecord) -> int:
    """The model step from which the scene stops changing: the frame after the last one whose truth has the
    hand moving (0 where it never moves)."""
    moving = [t.stamp.sim_time_s for t in trial.truths.values() if t.phase in MOVING_PHASES]
    if not moving:
        return 0
    later = [t.stamp.sim_time_s for t in trial.truths.values() if t.stamp.sim_time_s > max(moving)]
    return round(1000 * (min(later) if later else max(moving)))


def _true(held: list[float] | None, angle: float | None) -> list[float] | None:
    """A held input with its angle set to `angle` (its strength kept); None stays None (nothing was said)."""
    if held is None or angle is None:
        return held
    return [float(angle), float(held[1])]


def counterfactual_onset(path: Path, window: int, still_from: int, ball: float | None = None,
                         pointed: float | None = None) -> tuple[int | None, str]:
    """Replay a record with the object's angle at `ball` and the pointing angles at `pointed` (None: as
    recorded). Returns (onset or None, how): "saccade" (within the record), "extended" (after the record's
    pre-saccade inputs, held), "censored" (none by the window), "not_replayable" (the scene still moved when
    the pipeline saccaded, and this replay had not saccaded by then)."""
    from deixis_fields.service.record import hold, start

    live, data = start(path, first_saccade=True)
    segments = data["segments"]
    cut = next((i for i, s in enumerate(segments) if s.get("release")), len(segments))
    last: dict[str, Any] | None = None
    for seg in segments[:cut]:
        seg = {**seg, "object": _true(seg.get("object"), ball), "edge": _true(seg.get("edge"), pointed),
               "flow": _true(seg.get("flow"), pointed)}
        hold(live, seg)
        events = live.advance(max(0, min(seg["to_step"], window) - live.step))
        if events:
            return int(events[0].onset), "saccade"
        last = seg
        if live.step >= window:
            return None, "censored"
    if last is None:
        return None, "not_replayable"
    if cut < len(segments) and live.step < still_from:
        return None, "not_replayable"
    hold(live, {**last, "flow": None})  # the scene holds still: the ball, the hand's point, no motion
    events = live.advance(window - live.step)
    if events and events[0].onset <= window:
        return int(events[0].onset), "extended"
    return None, "censored"


def model_onsets(meta: dict[str, Any], scenario: str, trials: list[int], window: int,
                 scene: dict[str, float | None], noise_method: str | None) -> tuple[list[int | None] | None, dict]:
    """The field model's onsets of these trials on the scenario's protocol (the model, variant and params the
    fields service ran, from its record), and a note of what was paired: (None, note) where it cannot be."""
    from deixis_fields.spec import ModelSpec, ProtocolSpec, SpecError
    from deixis_fields.trial import TrialSetup, run_condition

    model = ModelSpec.load(meta["model"], variant=meta.get("variant"))
    for name, value in meta.get("params", {}).items():
        model.set_param(name, value)
    protocols = ProtocolSpec.load(meta["model"])
    try:
        cond = protocols.condition(scenario)
    except (KeyError, SpecError):
        return None, {"paired": False, "why": f"the {meta['model']} protocols have no condition {scenario!r}"}
    setup = TrialSetup(model, protocols, int(meta["seed"]))
    if noise_method is not None and setup.noise_method != noise_method:
        return None, {"paired": False, "why": f"the pipeline integrated {noise_method} noise, this engine would "
                                              f"take {setup.noise_method}: the same seed, other noise"}
    res = run_condition(setup, scenario, max(trials) + 1, t_max=window)
    places = {s.input: s.position for s in cond.stimuli if s.input in ("object", "edge")}
    wanted = {"object": scene.get("ball"), "edge": scene.get("pointed")}
    matches = all(wanted[k] is None or (k in places and abs(places[k] - float(wanted[k] or 0)) <= ANGLE_TOL_RAD)
                  for k in wanted)
    onsets = [int(res.onset[k]) if res.onset[k] >= 0 else None for k in trials]
    note = {"paired": True, "model": meta["model"], "variant": meta.get("variant"), "protocol": scenario,
            "seed": int(meta["seed"]), "noise_method": setup.noise_method, "protocol_places": places,
            "protocol_matches_scene": matches}
    return onsets, note


def paired_statistics(scenario: str, trials: list[TrialRecord], rows: list[dict[str, Any]], record_dir: Path | None,
                      window: int, noise_method: str | None) -> dict[str, Any]:
    """Per scenario: the pipeline and the field model on the same trials, their paired difference with its
    sign-test CI, the stage decomposition, and the paper's single run as a percentile of each distribution."""
    by_index = {t.index: t for t in trials}
    paths = {r["trial"]: record_dir / f"trial{r['trial']}.json" for r in rows} if record_dir else {}
    have = [r for r in rows if r["trial"] in paths and paths[r["trial"]].exists()]
    out: dict[str, Any] = {"window": window, "trials": len(rows), "recorded": len(have)}
    if not have:
        return {**out, "paired": False, "why": "no recorded inputs (the fields service records them to pair)"}
    import json

    meta = {k: v for k, v in json.loads(paths[have[0]["trial"]].read_text()).items() if k != "segments"}
    idx = [r["trial"] for r in have]
    scene = {"ball": have[0].get("ball_angle_rad"), "pointed": have[0].get("pointed_angle_rad")}
    model, note = model_onsets(meta, scenario, idx, window, scene, noise_method)
    out.update(note)
    series: dict[str, list[float | None]] = {"pipeline": [r["onset_step"] for r in have]}
    if model is not None:
        series["model"] = list(model)
    hows: dict[str, dict[str, int]] = {}
    for name, truth in (("object_true", ("ball",)), ("all_true", ("ball", "pointed"))):
        values: list[float | None] = []
        how: dict[str, int] = {}
        for r in have:
            ball = r.get("ball_angle_rad")
            pointed = r.get("pointed_angle_rad") if "pointed" in truth else None
            onset, what = counterfactual_onset(paths[r["trial"]], window, still_from_step(by_index[r["trial"]]),
                                               ball, pointed)
            values.append(math.nan if what == "not_replayable" else onset)  # NaN: unknown, left out
            how[what] = how.get(what, 0) + 1
        series[name], hows[name] = values, how
    out["replays"] = hows
    out["onset"] = {k: onset_summary([v for v in s if not _unknown(v)], window) for k, s in series.items()}
    out["per_trial"] = [{"trial": k, **{name: s[i] for name, s in series.items()}} for i, k in enumerate(idx)]
    pairs = {"pipeline_minus_model": ("pipeline", "model"), **{k: v[:2] for k, v in COMPONENTS.items()}}
    diffs = {}
    for name, (a, b) in pairs.items():
        if a not in series or b not in series:
            continue
        keep = [i for i in range(len(idx)) if not (_unknown(series[a][i]) or _unknown(series[b][i]))]
        d = paired_difference([series[a][i] for i in keep], [series[b][i] for i in keep], window)
        d["left_out"] = len(idx) - len(keep)
        diffs[name] = d
    out["difference"] = diffs
    comps = {k: diffs[k]["median"] for k in COMPONENTS if k in diffs and diffs[k]["n"]}
    if comps:  # shown: the paired difference's CI excludes 0 (else there is nothing the parts must explain)
        top = max(comps, key=lambda k: abs(comps[k]))
        ci = diffs.get("pipeline_minus_model", {}).get("median_ci95", [math.nan, math.nan])
        shown = bool(not any(math.isnan(c) for c in ci) and (ci[0] > 0 or ci[1] < 0))
        out["explained_by"] = {"component": top, "what": COMPONENTS[top][2], "median": comps[top], "shown": shown}
    paper = PAPER_ONSET_STEP.get(scenario)
    if paper is not None:
        out["paper_percentile"] = {k: percentile_of(paper, [v for v in series[k] if not _unknown(v)], window)
                                   for k in ("pipeline", "model") if k in series}
    return out


def _unknown(v: float | None) -> bool:
    return v is not None and isinstance(v, float) and np.isnan(v)
