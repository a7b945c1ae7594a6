"""The pure core of robot_sim's loop: the clock, the lock-step handshake, resends and the end of a trial.

Why apart from the shell: these rules decide every number a lock-step run produces (which frame a saccade is
applied at, when a trial ends, what is sent again), and here they run with a fake simulation, acks handed in
directly and an injected clock, so tests check them without a bus or a GL context; the shell (service.py)
only turns a `Frame` into three messages on the bus and the driver's counts into bus counters.

Rules (as the service's docstring states them for its users):
* A trial has `n_frames` frames; frame N is stamped Stamp(N, sim time, trial, run). Trial k is reset with
  `base_seed + k`; `trials` of them run (0: until stopped). Commands still queued at a trial's start are
  dropped as stale.
* `realtime`: frame N goes out at start + N / fps of wall time. `lockstep`: frame N+1 is rendered only after a
  StepAck of (trial, N) from `ack_service` (any service if empty) of this run (or of run 0); without one within
  `lockstep_timeout_s` the very same frame is sent again and counted in `resends`.
* After frame N is acked (or sent, in real time) the queued saccade commands are applied at frame N's sim
  time; a command of another trial or run, or stamped later than frame N, is stale: dropped and counted.
* `end_after_saccade_s`: a trial ends once round(end_after_saccade_s · fps) frames have followed the frame at
  which its first saccade was accepted.
"""

from __future__ import annotations

import logging
import math
import queue
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from deixis_proto import ACK, CameraFrame, EyeState, SaccadeCommand, SceneTruth, Stamp, StepAck

from .motor import SaccadeResult
from .sightings import Sightings

CLOCKS = ("realtime", "lockstep")


@dataclass(frozen=True)
class Pace:
    """How the loop runs: its clock, the lock-step timeout, whose acks count, and when trials end."""

    fps: float = 30.0
    clock: str = "realtime"
    lockstep_timeout_s: float = 2.0
    ack_service: str = ACK.publisher
    max_frames: int = 0
    trials: int = 0
    end_after_saccade_s: float | None = None
    objects_wait_s: float = 0.2

    def n_frames(self, duration_s: float) -> int:
        """Frames per trial: `max_frames`, else every frame of `duration_s` at `fps` (t = 0 included)."""
        return self.max_frames or max(1, math.floor(duration_s * self.fps + 1e-9) + 1)


@dataclass(frozen=True)
class Frame:
    """One frame's three messages, published together (and again, unchanged, on a resend)."""

    camera: CameraFrame
    gaze: EyeState
    truth: SceneTruth


class Stage(Protocol):
    """What the driver needs of a Simulation (a fake one in the tests)."""

    width: int
    height: int

    @property
    def sim_time_s(self) -> float: ...
    def reset(self, seed: int | None = None) -> None: ...
    def advance(self, dt_s: float) -> None: ...
    def render(self) -> np.ndarray: ...
    def eye_state(self) -> dict[str, Any]: ...
    def truth(self) -> dict[str, Any]: ...
    def command_saccade(self, angle_rad: float, objects: Any = (),
                        target_deg: tuple[float, float] | None = None) -> SaccadeResult: ...


class Outlet(Protocol):
    """Where the driver's results go: the shell publishes frames and counts what was dropped or refused."""

    def send(self, frame: Frame) -> None: ...
    def dropped(self, cmd: SaccadeCommand, driver: TrialDriver) -> None: ...
    def refused(self, cmd: SaccadeCommand, result: SaccadeResult) -> None: ...


class TrialDriver:
    """Runs trials of a Stage frame by frame; acks and saccade commands are offered to it from any thread."""

    def __init__(self, pace: Pace, outlet: Outlet, run_id: int, stopping: threading.Event | None = None,
                 sightings: Sightings | None = None, clock: Callable[[], float] = time.monotonic,
                 sleep: Callable[[float], bool] | None = None, log: logging.Logger | None = None) -> None:
        if pace.clock not in CLOCKS:
            raise ValueError(f"clock must be one of {CLOCKS}, got {pace.clock!r}")
        self.pace, self.outlet, self.run_id = pace, outlet, run_id
        self.stopping = stopping if stopping is not None else threading.Event()
        self.sightings = sightings if sightings is not None else Sightings()  # an empty one is falsy
        self.clock = clock
        self.sleep = sleep or self.stopping.wait  # True: stopped while waiting
        self.log = log or logging.getLogger("deixis.robot_sim")
        self.trial = 0
        self.seq = -1
        self.resends = 0
        self.stale = 0
        self.saccade_frame: int | None = None  # the frame at which this trial's first saccade was accepted
        self._saccades: queue.Queue[SaccadeCommand] = queue.Queue()
        self._acked: tuple[int, int] | None = None
        self._ack_cond = threading.Condition()
        self._last: Frame | None = None

    def offer_ack(self, ack: StepAck) -> None:
        """An ack from the bus: it counts when it is of the frame now waiting, from the right service and run."""
        if self.pace.ack_service and ack.service != self.pace.ack_service:
            return
        with self._ack_cond:
            if ack.stamp.key == (self.trial, self.seq) and ack.stamp.run in (0, self.run_id):
                self._acked = ack.stamp.key
                self._ack_cond.notify_all()

    def offer_saccade(self, cmd: SaccadeCommand) -> None:
        """A saccade command from the bus, queued until the frame it follows is done."""
        self._saccades.put(cmd)

    def run(self, stage: Stage, base_seed: int, duration_s: float, name: str = "",
            before_trial: Callable[[int], None] | None = None) -> None:
        """Every trial (see the module docstring), in the calling thread, until done or stopped; `name` (the
        scenario's) is for the log. `before_trial(k)` runs before trial k's reset: the shell's hook to put that
        trial's varied scene on the stage (vary_scene), so the trial count stays the driver's alone."""
        n_frames = self.pace.n_frames(duration_s)
        while not self.stopping.is_set() and (self.pace.trials == 0 or self.trial < self.pace.trials):
            if before_trial is not None:
                before_trial(self.trial)
            self.run_trial(stage, base_seed + self.trial, n_frames, name)
            with self._ack_cond:
                self.trial += 1

    def run_trial(self, stage: Stage, seed: int, n_frames: int, name: str = "") -> None:
        """One trial of `n_frames` frames from a reset with `seed`; returns early when it ends or is stopped."""
        pace = self.pace
        stage.reset(seed)
        self._drain(stage, apply=False)
        self.log.info("trial %d: %s, seed %d, %d frames, %s clock", self.trial, name, seed, n_frames, pace.clock)
        start = self.clock()
        self.saccade_frame = None
        for n in range(n_frames):
            if self.stopping.is_set():
                return
            if self._ended(n):
                self.log.info("trial %d ends %.2f s after its first saccade (frame %d)", self.trial,
                              pace.end_after_saccade_s, self.saccade_frame)
                return
            if pace.clock == "realtime":
                delay = start + n / pace.fps - self.clock()
                if delay > 0 and self.sleep(delay):
                    return
            with self._ack_cond:
                self.seq, self._acked = n, None
            self._last = self._frame(stage, n)
            self.outlet.send(self._last)
            if pace.clock == "lockstep" and not self._await_ack(n):
                return
            self._drain(stage, apply=True)
            if n + 1 < n_frames:
                stage.advance(1.0 / pace.fps)

    def _ended(self, n: int) -> bool:
        after = self.pace.end_after_saccade_s
        return self.saccade_frame is not None and after is not None and \
            n > self.saccade_frame + round(after * self.pace.fps)

    def _frame(self, stage: Stage, n: int) -> Frame:
        stamp = Stamp(n, stage.sim_time_s, self.trial, self.run_id)
        img = stage.render()
        eyes = stage.eye_state()  # the frame carries the same ahead_px as its eye state (one projection)
        camera = CameraFrame(stamp=stamp, width=stage.width, height=stage.height, encoding="rgb8",
                             data=memoryview(img.tobytes()), ahead_px=eyes["ahead_px"])
        return Frame(camera, EyeState(stamp=stamp, **eyes), SceneTruth(stamp=stamp, **stage.truth()))

    def _await_ack(self, n: int) -> bool:
        """Wait for frame n's ack, sending the frame again after each timeout; False when stopped."""
        want = (self.trial, n)
        timeout_s = self.pace.lockstep_timeout_s
        while not self.stopping.is_set():
            with self._ack_cond:
                if self._ack_cond.wait_for(lambda: self._acked == want or self.stopping.is_set(),
                                           timeout_s) and self._acked == want:
                    return True
            if self.stopping.is_set():
                break
            self.resends += 1
            self.log.warning("lockstep: no ack for frame %d of trial %d within %.1f s; sending it again",
                             n, self.trial, timeout_s)
            assert self._last is not None
            self.outlet.send(self._last)
        return False

    def _drain(self, stage: Stage, apply: bool) -> None:
        """Hand queued saccade commands to the motor control (or drop them at a trial's start)."""
        while True:
            try:
                cmd = self._saccades.get_nowait()
            except queue.Empty:
                return
            if not apply or cmd.stamp.trial != self.trial or cmd.stamp.seq > self.seq or \
                    cmd.stamp.run not in (0, self.run_id):
                self.stale += 1
                self.outlet.dropped(cmd, self)
                continue
            wait_s = self.pace.objects_wait_s if self.pace.clock == "lockstep" else 0.0
            seen = self.sightings.for_command(cmd.stamp, (self.trial, self.seq), wait_s)
            result = stage.command_saccade(cmd.angle_rad, seen, cmd.target_deg)
            if result.accepted and self.saccade_frame is None:
                self.saccade_frame = self.seq
            if result.accepted:
                self.log.info("saccade to %.3f rad at t=%.3f s (frame %d, onset step %d): aimed at %s (%.1f, %.1f)",
                              cmd.angle_rad, stage.sim_time_s, self.seq, cmd.onset_step, result.aimed_at,
                              *(result.target_px or (math.nan, math.nan)))
            else:
                self.outlet.refused(cmd, result)
