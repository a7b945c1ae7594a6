"""Recorded inputs: what the service integrated, per model-step interval, as a JSON file that replays alone.

The service writes one segment per frame: the steps it integrated (`from_step` < t <= `to_step`) and the live
inputs it held meanwhile. Replaying the file through the engine with the same model, seed and trial gives the
same saccade at the same step: the experiment runner uses this to check the pipeline against the core.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from ..simulator import SaccadeEvent
from ..spec import ModelSpec, ProtocolSpec, SpecError
from ..trial import LIVE_INPUTS, LiveTrial, TrialSetup


class InputRecord:
    """Segments of held inputs, appended as a live trial advances, written as JSON."""

    def __init__(self, model: str, seed: int, trial: int, params: dict[str, float] | None = None,
                 variant: str | None = None, noise_method: str | None = None) -> None:
        # the variant (the age) is kept only when given: a record without one replays at the file's default;
        # so is the noise method (a record without one was made with "convolved", the only one then)
        self.meta: dict[str, Any] = {"model": model, "seed": seed, "trial": trial, "params": dict(params or {})}
        if variant is not None:
            self.meta["variant"] = str(variant)
        if noise_method is not None:
            self.meta["noise_method"] = str(noise_method)
        self.segments: list[dict[str, Any]] = []
        self._release: tuple[int, list[str]] | None = None

    def add(self, from_step: int, to_step: int, inputs: dict[str, tuple[float, float] | None],
            more_objects: list[tuple[float, float]] | None = None, gaze_drive: float | None = None) -> None:
        if to_step <= from_step:
            return
        held: dict[str, Any] = {k: None if v is None else [float(v[0]), float(v[1])] for k, v in inputs.items()}
        if more_objects:  # a scene of several objects; absent otherwise, so one-object records read as before
            held["more_objects"] = [[float(a), float(s)] for a, s in more_objects]
        if gaze_drive is not None:  # I_g in place of the protocol's (eyes.py, point engages); absent: the protocol's
            held["gaze_drive"] = float(gaze_drive)
        release = self._release
        if release is not None and release[0] == from_step:
            held["release"] = release[1]
        self._release = None
        last = self.segments[-1] if self.segments else None
        if last and last["to_step"] == from_step and "release" not in held and \
                all(last.get(k) == held.get(k) for k in (*LIVE_INPUTS, "more_objects", "gaze_drive")):
            last["to_step"] = to_step
        else:
            self.segments.append({"from_step": from_step, "to_step": to_step, **held})

    def release(self, step: int, names: tuple[str, ...] | list[str]) -> None:
        """Fields let go at `step` (eyes.py, release): the segment that starts there carries them."""
        self._release = (step, list(names))

    def to_dict(self) -> dict[str, Any]:
        return {**self.meta, "segments": self.segments}

    def write(self, path: str | Path) -> None:
        Path(path).write_text(json.dumps(self.to_dict(), indent=1) + "\n")


def start(path: str | Path, model: ModelSpec | None = None, protocols: ProtocolSpec | None = None,
          seed: int | None = None, first_saccade: bool = True) -> tuple[LiveTrial, dict[str, Any]]:
    """A recorded file read and checked, and the live trial it was recorded from, at step 0."""
    try:
        data = json.loads(Path(path).read_text())
    except (OSError, json.JSONDecodeError) as exc:
        raise SpecError(f"{path}: cannot read a recorded-inputs JSON file: {exc}") from exc
    for key in ("model", "seed", "trial", "segments"):
        if key not in data:
            raise SpecError(f"{path}: missing key {key!r}")
    model = model or ModelSpec.load(data["model"], variant=data.get("variant"))
    for name, value in data.get("params", {}).items():
        model.set_param(name, value)
    protocols = protocols or ProtocolSpec.load(data["model"])
    setup = TrialSetup(model, protocols, data["seed"] if seed is None else seed, first_saccade=first_saccade)
    recorded = data.get("noise_method", "convolved")
    if recorded != setup.noise_method:  # the same seed gives other noise: the replay would not be the run
        raise SpecError(f"{path}: recorded with noise method {recorded!r}, this replay would take "
                        f"{setup.noise_method!r} (set DEIXIS_FIELDS_NOISE={recorded})")
    live = LiveTrial(setup, trial=int(data["trial"]))
    return live, data


def hold(live: LiveTrial, seg: dict[str, Any]) -> None:
    """Set the live trial as one recorded segment held it: its releases first, then its inputs."""
    held = {k: seg.get(k) for k in LIVE_INPUTS}
    if seg.get("release"):
        live.release(seg["release"])
    live.set_fixation(held["fixation"][1] if held["fixation"] else None)
    if seg.get("more_objects") and held["object"]:
        live.set_objects([held["object"][0]] + [a for a, _ in seg["more_objects"]], held["object"][1])
    else:
        live.set_object(*(held["object"] or [None]))
    edge, flow = held["edge"] or [None, 1.0], held["flow"] or [None, 1.0]
    live.set_pointing(edge[0], flow[0], edge[1], flow[1])
    live.set_gaze_drive(seg.get("gaze_drive"))


def replay(path: str | Path, model: ModelSpec | None = None, protocols: ProtocolSpec | None = None,
           seed: int | None = None, first_saccade: bool = True) -> tuple[list[SaccadeEvent], int, dict]:
    """Run a recorded file through the engine alone; returns (saccade events, last step, the file's dict)."""
    live, data = start(path, model, protocols, seed, first_saccade)
    events: list[SaccadeEvent] = []
    for i, seg in enumerate(data["segments"]):
        if seg["from_step"] != live.step:
            raise SpecError(f"{path}: segments[{i}] starts at step {seg['from_step']}, expected {live.step}")
        hold(live, seg)
        events += live.advance(seg["to_step"] - seg["from_step"])
    return events, live.step, data
