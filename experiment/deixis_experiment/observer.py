"""What the experiment sees of a run: every trial's frames, eye states, activations and saccades, from the bus.

Pure bookkeeping (no bus): the runner feeds it decoded messages. Each topic has one publisher and arrives in
order, so a trial boundary is where a topic's `stamp.seq` goes back to 0; saccades carry the fields service's
trial counter instead, since a trial may have none.
"""

from __future__ import annotations

import math
import threading
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from deixis_proto import EyeState, FieldActivation, Message, SaccadeCommand, SceneTruth, StepAck


def _wrap(a: float) -> float:
    return (a + math.pi) % (2 * math.pi) - math.pi


@dataclass
class TrialRecord:
    """One trial as seen on the bus."""

    index: int
    truths: dict[int, SceneTruth] = field(default_factory=dict)
    gazes: dict[int, EyeState] = field(default_factory=dict)
    activations: list[FieldActivation] = field(default_factory=list)
    saccades: list[SaccadeCommand] = field(default_factory=list)
    acks: int = 0

    @property
    def frames(self) -> int:
        return len(self.truths)

    def first_saccade(self) -> SaccadeCommand | None:
        return self.saccades[0] if self.saccades else None

    def landing_error_deg(self) -> float | None:
        """Angle between gaze and ball once the eyes settled after the first saccade (None: never settled)."""
        sac = self.first_saccade()
        if sac is None:
            return None
        for seq in sorted(self.truths):
            gaze = self.gazes.get(seq)
            if seq > sac.stamp.seq and gaze is not None and gaze.settled and gaze.fixation_angle_rad is not None:
                return self.truths[seq].gaze_to_ball_deg
        return None

    def pointed_angle(self, before_seq: int | None = None) -> float | None:
        """Where the hand points: the pointed angle at hold (the last frame before the saccade moved the eyes,
        else the last frame), not a transport frame's, which follows the moving fingertip."""
        seqs = [s for s in sorted(self.truths) if self.truths[s].pointed_angle_rad is not None]
        held = [s for s in seqs if self.truths[s].phase == "hold" and (before_seq is None or s <= before_seq)]
        pick = held or [s for s in seqs if before_seq is None or s <= before_seq] or seqs
        return self.truths[pick[-1]].pointed_angle_rad if pick else None

    def summary(self) -> dict[str, Any]:
        sac = self.first_saccade()
        truth = self.truths[min(self.truths)] if self.truths else None
        out: dict[str, Any] = {"trial": self.index, "frames": self.frames, "saccades": len(self.saccades)}
        if truth is not None:
            out.update(ball_angle_rad=truth.ball_angle_rad)
            out["pointed_angle_rad"] = self.pointed_angle(sac.stamp.seq if sac else None)
        if sac is None:
            out.update(onset_step=None, angle_rad=None, winner=None, landing_error_deg=None)
            return out
        out.update(onset_step=sac.onset_step, angle_rad=sac.angle_rad, landing_error_deg=self.landing_error_deg())
        out["winner"] = winner(sac.angle_rad, out.get("ball_angle_rad"), out.get("pointed_angle_rad"))
        return out

    def history(self) -> dict[str, Any]:
        """The fields' activations over time as arrays: steps (T,), fields name -> (T, samples), nodes (T,)."""
        acts = sorted(self.activations, key=lambda a: a.step)
        if not acts:
            return {"steps": np.zeros(0, int), "fields": {}, "nodes": {}, "coords": np.zeros(0)}
        steps = np.array([a.step for a in acts])
        names = list(acts[0].fields)
        return {
            "steps": steps,
            "fields": {n: np.array([a.fields[n] for a in acts if n in a.fields]) for n in names},
            "nodes": {n: np.array([a.nodes.get(n, np.nan) for a in acts]) for n in acts[0].nodes},
            "coords": np.linspace(acts[0].x_min_rad, acts[0].x_max_rad, acts[0].samples),
        }


SAME_PLACE_RAD = math.radians(10.0)


def winner(angle: float, ball: float | None, pointed: float | None) -> str | None:
    """Which location the saccade went to: the nearer of the ball and the pointed place (one place, the ball,
    when the hand points within 10 degrees of it, as in `congruent`)."""
    if ball is None:
        return None
    if pointed is None or abs(_wrap(pointed - ball)) < SAME_PLACE_RAD:
        return "ball"
    return "ball" if abs(_wrap(angle - ball)) <= abs(_wrap(angle - pointed)) else "pointed"


class Observer:
    """Sorts a run's messages into trials; thread-safe, fed from bus callbacks."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self.trials: dict[int, TrialRecord] = {}
        self._index: dict[str, int] = {}
        self._last_seq: dict[str, int] = {}

    def _trial_of(self, stream: str, seq: int) -> TrialRecord:
        last = self._last_seq.get(stream)
        if last is None:
            self._index[stream] = 0
        elif seq < last or (seq == 0 and last != 0):
            self._index[stream] += 1
        self._last_seq[stream] = seq
        return self._get(self._index[stream])

    def _get(self, index: int) -> TrialRecord:
        if index not in self.trials:
            self.trials[index] = TrialRecord(index)
        return self.trials[index]

    def add(self, msg: Message) -> None:
        with self._lock:
            if isinstance(msg, SaccadeCommand):
                self._get(msg.stamp.trial).saccades.append(msg)
                return
            seq = msg.stamp.seq  # type: ignore[attr-defined]
            if isinstance(msg, SceneTruth):
                self._trial_of("truth", seq).truths[seq] = msg
            elif isinstance(msg, EyeState):
                self._trial_of("gaze", seq).gazes[seq] = msg
            elif isinstance(msg, FieldActivation):
                self._trial_of("activation", seq).activations.append(msg)
            elif isinstance(msg, StepAck):
                self._trial_of("ack", seq).acks += 1

    def snapshot(self) -> list[TrialRecord]:
        with self._lock:
            return [self.trials[k] for k in sorted(self.trials)]

    def frames_seen(self) -> int:
        with self._lock:
            return sum(t.frames for t in self.trials.values())
