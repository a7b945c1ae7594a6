"""Frame-driven integration: the pure core of the fields service (no bus), testable on its own.

Model time follows the inputs' stamps: a frame with sim time t is model step round(t · 1000 / Δt) (Simulator.steps_in;
Δt = builder.STEP_MS, 1 ms).
When frame N is complete, the driver integrates from the current step up to frame N's step with the inputs
held from frame N−1, then takes frame N's inputs and holds them until the next frame. So the inputs of a frame
act on the steps after it, and the acknowledgement of frame N says "model time has reached frame N".

Rules:
* Complete = both an `Objects` and a `PointingEstimate` stamped with frame N have arrived (every stage answers
  each frame, an explicit "nothing" included) and, once the robot's eye state has been heard, frame N's
  `EyeState` too, unless a later frame's has come (then N's was lost on a newest-only link): the eye state
  decides where the eyes are and when they land, so a frame taken before its own would make the result depend
  on which callback ran first. An eye state never makes a frame pending by itself, so a frame that perception
  skipped does not wait for its timeout. An input that never comes: `input_timeout_s` after the first
  message of frame N arrived, frame N is processed with what arrived, the missing input keeping its held
  value; so the `object` scenario never stalls on a silent gesture stage. Frames are processed in order; a
  message for a frame already processed is dropped (and counted). A complete frame sheds every older pending
  one (counted as `shed`): in real time the driver works on the newest frame it can, so a backlog never builds
  and no saccade comes from a view seconds old; lock-step, one frame in flight, loses nothing.
* Trials: frames are keyed on `(stamp.trial, stamp.seq)` and processed in that order. A frame of a later trial
  than the current one resets the model to step 0 at rest with noise `default_rng([seed, stamp.trial])`; an
  input of an earlier trial is dropped and counted (`stale_trial`), never logged line by line. Within a trial
  a frame whose step does not advance integrates nothing. A message of another run of its source
  (`stamp.run`: robot_sim restarted, its trials counting from 0 again) starts afresh: what is pending of the old
  run is dropped and the new run's trial begins, even one with the same number; stragglers of a run that is
  over are dropped and counted like an old trial's. A trial id more than proto's MAX_TRIAL_JUMP beyond the highest
  of its run is refused and counted (`trial_jumps`): one forged stamp with trial 2**62 would otherwise make every
  real frame after it "an old trial" (which publisher's run is followed at all is the bus's: sources.py).
* The eyes (eyes.py): inputs are off from a saccade's onset until the eyes have landed, the perception and
  pointing fields are released at the saccade and on landing, a foveated object drives the fixation node
  unless the hand is seen moving to another place, and a held point at that object lowers the gaze-change
  drive.
* A jump in sim time of more than `max_gap_steps` between frames is not integrated in full: the model
  integrates the last `max_gap_steps` steps before the frame (the earlier ones are counted as skipped), so a
  bad stamp cannot hang the service.
* Inputs, head-centred: every object (or those named `object_name`) gives one Gaussian of the perception input
  at its angle around the frame's `ahead_px` (the robot's eye state says where the head's straight-ahead point
  is; without one, the object's own angle around the image centre); a foveated object drives the fixation node
  instead. `gesture=False` gives no pointing input, else each network's angle that is not None (strength 1,
  or the message's strengths when `use_strengths`); an angle that points at the fixated object points at the
  model's fovea (eyes.py, point at the fovea).
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from deixis_proto import EyeState, Objects, PointingEstimate, SourceRuns, Stamp, head_angle

from ..simulator import SaccadeEvent
from ..trial import LiveTrial, TrialSetup
from .eyes import EyeRules, Flight
from .record import InputRecord


@dataclass
class FrameOutput:
    """What processing one frame produced, for the shell to publish."""

    stamp: Stamp
    trial: int
    model_step: int
    saccades: list[SaccadeEvent] = field(default_factory=list)
    snapshots: list[tuple[int, dict[str, np.ndarray]]] = field(default_factory=list)
    timed_out: bool = False
    new_trial: bool = False
    landed: bool = False


@dataclass
class _Pending:
    stamp: Stamp
    first_s: float
    objects: Objects | None = None
    pointing: PointingEstimate | None = None


@dataclass(frozen=True)
class FrameRules:
    """How the driver turns frames into model steps and inputs (the module docstring's rules), in one object."""

    input_timeout_s: float = 0.5  # a frame missing an input is processed this long after its first message
    activation_every_steps: int = 0  # a snapshot every N steps (0: one per frame)
    record_path: str = ""  # where each trial's inputs are recorded ("{trial}" in it: one file each); "": none
    use_strengths: bool = False  # take the pointing networks' strengths (else 1)
    object_name: str = ""  # only objects of this name are seen ("": all)
    max_gap_steps: int = 5000  # a longer jump in sim time integrates only its last this many steps


class FrameDriver:
    """Collects per-frame inputs, decides when a frame is ready and integrates the live trial through it."""

    def __init__(self, setup: TrialSetup, rules: FrameRules = FrameRules(), eyes: EyeRules | None = None,
                 clock: Callable[[], float] = time.monotonic) -> None:
        """A driver of the live trials of `setup` (trial k: noise `default_rng([setup.seed, k])`)."""
        self.setup, self.rules = setup, rules
        self.trial = LiveTrial(setup, trial=0)
        self.eyes = eyes or EyeRules()
        self.flight = Flight(self.eyes)
        self.clock = clock
        self.skipped_steps = 0
        self.trial_no = 0
        self.last_key: tuple[int, int] | None = None
        self.pending: dict[tuple[int, int], _Pending] = {}
        self.lock = threading.RLock()
        self.dropped = 0
        self.shed = 0  # older pending frames dropped because a newer one was complete (ready)
        self.stale_trial = 0
        self.trial_jumps = 0
        self.foveated_frames = 0
        self.fixated_angle: float | None = None  # the head-centred angle of the object the eyes are on, if any
        self.disengaged = False  # the newest pointing saw the hand moving away from it (eyes.py, motion disengages)
        self.held_edge: float | None = None  # the newest pointing's edge (held-point) angle, None: no gesture
        self.gazes: dict[tuple[int, int], EyeState] = {}  # the robot's eye state per frame, never a pending frame
        self.gaze_known = False
        self.ahead_px: tuple[float, float] | None = None  # the newest integrated frame's straight-ahead pixel
        self.source_runs = SourceRuns()
        self._restarted = False  # a new run of the source replaced an old one: its next frame is a new trial
        self.record = self._new_record()

    def _new_record(self) -> InputRecord | None:
        if not self.rules.record_path:
            return None
        model = self.trial.model  # the variant (an age) goes with the record, so it replays at that age
        return InputRecord(model.name, self.setup.seed, self.trial_no, dict(model.overrides),
                           variant=None if model.variant is None else str(model.variant),
                           noise_method=self.trial.engine.noise_method)

    def offer(self, msg: Objects | PointingEstimate | EyeState) -> None:
        """Take one input message (from any thread). An eye state completes a pending frame but never makes
        one pending (the module docstring's rules)."""
        with self.lock:
            key = msg.stamp.key
            verdict = self.source_runs.see(msg.stamp.run, msg.stamp.trial)
            if verdict == "stale":
                self.stale_trial += 1  # a straggler of a run that is over
                return
            if verdict == "jump":
                self.trial_jumps += 1  # a trial id no source counts to: a forged or broken stamp
                return
            if verdict == "new":
                self._new_run()
            if isinstance(msg, EyeState):
                self.gaze_known = True
                if self.last_key is None or key > self.last_key:
                    self.gazes[key] = msg
                    while len(self.gazes) > 512:
                        del self.gazes[min(self.gazes)]
                return
            if self.last_key is not None and key <= self.last_key:
                if key[0] < self.last_key[0]:
                    self.stale_trial += 1  # an input of a trial that is over
                else:
                    self.dropped += 1  # late for a frame already processed
                return
            p = self.pending.setdefault(key, _Pending(msg.stamp, self.clock()))
            if isinstance(msg, Objects):
                p.objects = msg
            else:
                p.pointing = msg

    def _new_run(self) -> None:
        """The source started anew: forget the old run's pending frames and order; its next frame is a trial."""
        self.pending.clear()
        self.gazes.clear()
        self.last_key = None
        self._restarted = True

    def ready(self) -> list[_Pending]:
        """Frames to process now: the newest complete one, else the oldest after its timeout (and on in order).

        Load is shed, not queued: a complete frame makes every older pending frame worthless (its inputs are
        older than the newest view, and in real time the stages answer only the newest frames anyway), so those
        are dropped and counted (`shed`) instead of each waiting out its timeout ahead of it; model time still
        runs through them, with the inputs held from the last frame taken. Lock-step has one frame in flight at a
        time, so it never sheds and stays lossless.
        """
        out = []
        with self.lock:
            now = self.clock()
            keys = sorted(self.pending)
            complete = [k for k in keys if self._complete(self.pending[k])]
            if complete:
                newest = complete[-1]
                for key in keys:
                    if key < newest:
                        del self.pending[key]
                        self.shed += 1
                return [self.pending.pop(newest)]
            for key in keys:
                if now - self.pending[key].first_s >= self.rules.input_timeout_s:
                    out.append(self.pending.pop(key))
                else:
                    break
        return out

    def _complete(self, p: _Pending) -> bool:
        return p.objects is not None and p.pointing is not None and self._eyes_heard(p.stamp.key)

    def _eyes_heard(self, key: tuple[int, int]) -> bool:
        """Whether frame `key` need not wait for its eye state: none is coming, it came, or a later one did."""
        return not self.gaze_known or key in self.gazes or (bool(self.gazes) and max(self.gazes) > key)

    def process(self, p: _Pending) -> FrameOutput:
        """Integrate through frame `p` and take its inputs (see the module docstring)."""
        with self.lock:
            step = self.trial.engine.steps_in(p.stamp.sim_time_s)
            if self.last_key is not None and p.stamp.key <= self.last_key:  # overtaken while it waited
                self.dropped += 1
                return FrameOutput(p.stamp, self.trial_no, self.trial.step)
            new_trial = p.stamp.trial != self.trial_no or self._restarted
            self._restarted = False
            if new_trial:
                self._write_record()
                self.trial_no = p.stamp.trial
                self.trial.reset(seed=self.setup.seed, trial=self.trial_no)
                self.flight.reset()
                self.disengaged = False
                self.held_edge = None
                self.record = self._new_record()
            self.last_key = p.stamp.key
            out = FrameOutput(p.stamp, self.trial_no, step, new_trial=new_trial,
                              timed_out=p.objects is None or p.pointing is None)
            if step - self.trial.step > self.rules.max_gap_steps:  # a jump in sim time: integrate a bounded part
                self.skipped_steps += step - self.trial.step - self.rules.max_gap_steps
                self.trial.engine.t = step - self.rules.max_gap_steps
            start = self.trial.step
            if step > start:
                held, more, drive = self.trial.inputs(), self.trial.more_objects(), self.trial.gaze_drive
                every = self.rules.activation_every_steps
                chunk = every if every > 0 else step - start
                while self.trial.step < step:
                    n = min(chunk, step - self.trial.step)
                    out.saccades += [e for e in self.trial.advance(n) if e.offset is None]
                    if every > 0:
                        out.snapshots.append((self.trial.step, self.trial.activations()))
                if self.record is not None:
                    self.record.add(start, step, held, more, drive)
            if self.rules.activation_every_steps <= 0:
                out.snapshots.append((self.trial.step, self.trial.activations()))
            gaze = self.gazes.pop(p.stamp.key, None)
            for k in [k for k in self.gazes if k < p.stamp.key]:
                del self.gazes[k]
            newest = self.gazes[max(self.gazes)] if self.gazes else gaze
            if out.saccades:  # the eyes are about to move: what the eye-centred fields hold is of the old view
                self.flight.start(p.stamp.sim_time_s, out.saccades[-1].landing)
                self._release()
            elif self.flight.landed(p.stamp.sim_time_s, bool(self.trial.engine.in_sacc[0]), gaze, self.gaze_known,
                                    newest):
                out.landed = True
                self._release()
            if gaze is not None and gaze.ahead_px is not None:
                self.ahead_px = (float(gaze.ahead_px[0]), float(gaze.ahead_px[1]))
            if self.flight.moving:  # saccadic suppression: what is seen while the eyes move is not taken
                self.trial.clear_inputs()
            else:
                self._take_inputs(p)
            out.model_step = self.trial.step
            self._write_record()
            return out

    def _release(self) -> None:
        self.trial.release(self.eyes.release)
        if self.record is not None:
            self.record.release(self.trial.step, self.eyes.release)

    def _take_inputs(self, p: _Pending) -> None:
        if p.objects is not None:
            objs = [o for o in p.objects.objects if not self.rules.object_name or o.name == self.rules.object_name]
            fixated = next((o for o in objs if self.eyes.foveated(o)), None)
            self.fixated_angle = None if fixated is None else head_angle(fixated, self.ahead_px)
            if fixated is not None:
                self.foveated_frames += 1
            self.trial.set_objects([head_angle(o, self.ahead_px) for o in objs if o is not fixated])
        if p.pointing is not None:
            m = p.pointing
            self.disengaged = m.gesture and self.eyes.disengaged(m.flow_angle_rad, self.fixated_angle)
            self.held_edge = m.edge_angle_rad if m.gesture else None
            if not m.gesture:
                self.trial.set_pointing(None, None)
            else:
                es = m.edge_strength if self.rules.use_strengths else 1.0
                fs = m.flow_strength if self.rules.use_strengths else 1.0
                self.trial.set_pointing(self._pointed(m.edge_angle_rad), self._pointed(m.flow_angle_rad), es, fs)
        engaged = self.fixated_angle is not None and not self.disengaged
        self.trial.set_gaze_drive(self.eyes.gaze_drive(self.held_edge, self.fixated_angle, self.disengaged))
        self.trial.set_fixation((self.eyes.fixation_level or None) if engaged else None)

    def _pointed(self, angle: float | None) -> float | None:
        """Where a pointed angle drives the pointing field: at the model's fovea when it points at the object
        the eyes are on (eyes.py, point at the fovea), else at the angle itself."""
        if angle is None or self.fixated_angle is None or not self.eyes.points_at(angle, self.fixated_angle):
            return angle
        eng = self.trial.engine
        return (eng.x_min + eng.x_max) / 2.0

    def _write_record(self) -> None:
        if self.record is not None and self.record.segments:
            self.record.write(Path(self.rules.record_path.format(trial=self.trial_no)))

    def set_params(self, values: dict[str, float]) -> None:
        """Change parameters live, all or none: a refused value leaves every parameter as it was."""
        with self.lock:
            spec = self.trial.model
            before = dict(spec.overrides)
            try:
                for name, value in values.items():
                    self.trial.set_param(str(name), value)
            except Exception:
                spec.overrides.clear()
                spec.overrides.update(before)
                self.trial.rebuild()
                raise

    def params(self) -> dict[str, float]:
        with self.lock:
            return {k: float(v) for k, v in self.trial.model.params().items()}
