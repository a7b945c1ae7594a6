"""robot_sim's thin shell: the Simulation on the bus, with a real-time and a lock-step clock.

Publishes, once per frame and all stamped Stamp(seq, sim_time_s, trial) with seq from 0 in each trial and
trial the service's trial counter (0, 1, ... in the order run):
CAMERA (CameraFrame rgb8), GAZE (EyeState), TRUTH (SceneTruth). Takes SACCADE (SaccadeCommand) and hands
each to the motor control, which validates it before any actuator moves (rejections are counted and logged).

Clocks. `realtime`: a frame every 1/fps of wall time. `lockstep`: frame N+1 is rendered only after a StepAck
(ACK) with stamp.key == (trial, N) arrived (from `ack_service`, any service if empty); without one within
`lockstep_timeout_s`, frame N is published again (same stamp) and the resend is logged. In lock-step the
camera and eye-state keys, newest-only in real time, are sent lossless (Zenoh BLOCK): a busy link may drop a
large frame under DROP, and a lock-step run must integrate every frame it rendered. Saccade commands that
arrive before the ack of frame N are applied at frame N's sim time, so a lock-step run is deterministic as long
as the fields service publishes a saccade before its ack of the same frame. A command of another trial
(stamp.trial != trial, or another run: stamp.run, a number picked anew at each start) or stamped with a seq
later than the last frame sent is stale: dropped before the motor
sees it, counted (`stale_saccades` in info(), `skipped` on the saccade key) and logged at most once per
period, since a restarted fields service or a burst at a trial boundary can send hundreds.

Motor control aims at the object the command means: robot_sim subscribes to OBJECTS (perception) and keeps
the few newest (sightings.py); a command uses the Objects stamped like itself, else the newest of this trial up
to the frame shown, else none (the semicircle). In lock-step the command waits up to `objects_wait_s` for its
frame's Objects when perception has been heard in this trial, so a run stays deterministic.

Ready before trials: with `stages` named (`deixis up` names the stages it starts that answer frames: perception,
features, gesture_nets, fields), the first trial starts only once each holds its ready token
`<prefix>/ready/<name>`, or after `wait_for_stages_s` with a warning that names the stages it runs without: a
frame sent while gesture_nets still loads its weights is a frame nobody reads, and the saccades that come late
for it are dropped as stale. Ready, not alive: liveliness says a stage holds a session, after its setup; the
ready token comes once it has warmed up and answers (fields: its engine's first step, seconds later after a
restart).

Trials end after `max_frames` (0: the scenario's `duration_s`, or `duration_s` here); `trials` of them run
(0: forever), each reset with seed + trial index. With `vary_scene` > 0 trial k shows the scenario varied by
its own draw (variation.py: camera noise, the person's arm and timing, the ball a few px), from
`default_rng([seed, k, variation.STREAM])`; off by default, so the live loop shows the scenario as written.
Rendering happens in run()'s thread, never in a callback.
These rules are the pure TrialDriver's (driver.py, tested without a bus); this module wires it to the bus.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, ClassVar

from deixis_proto import (
    ACK,
    CAMERA,
    GAZE,
    OBJECTS,
    SACCADE,
    TRUTH,
    SaccadeCommand,
    StepAck,
    new_run_id,
    ready_key,
)
from deixis_runtime import Service, ServiceConfig

from . import variation
from .driver import CLOCKS, Frame, Pace, TrialDriver
from .motor import MotorConfig, SaccadeResult
from .scenario import BUILTIN, Scenario, load_scenario
from .sightings import Sightings
from .simulation import Simulation


@dataclass(frozen=True)
class RobotSimConfig(ServiceConfig):
    scenario: str = field(default="congruent", metadata={
        "help": f"a built-in scenario ({', '.join(BUILTIN)}) or a scenario TOML file of your own"})
    seed: int | None = field(default=None, metadata={"help": "seed of trial 0 (None: the scenario's)"})
    ball_angle_rad: float | None = field(default=None, metadata={"help": "override: ball's image angle"})
    pointed_angle_rad: float | None = field(
        default=None, metadata={"help": "override: point at the table at this image angle (not the ball)"})
    onset_s: float | None = field(default=None, metadata={"help": "override: gesture onset"})
    transport_s: float | None = field(default=None, metadata={"help": "override: transport duration"})
    hold_s: float | None = field(default=None, metadata={"help": "override: hold, then retract (None: to the end)"})
    duration_s: float | None = field(default=None, metadata={"help": "override: trial length"})
    ball_distance_px: float | None = field(default=None, metadata={"help": "override: ball's distance from centre"})
    camera_noise_sigma: float | None = field(default=None, metadata={"help": "override: sensor noise (of 255)"})
    cue: str = field(default="", metadata={  # a str, not optional: the kind "none" must not read as None
        "help": "override, cueing scenario: the cue's kind (none, dynamic, static, motion, against; '': the file's)"})
    soa_s: float | None = field(default=None, metadata={"help": "override, cueing scenario: cue onset to target"})
    vary_scene: float = field(default=0.0, metadata={
        "help": "vary each trial's scene within the scenario at this level (0: off, every trial the same scene; "
                "1: camera noise, the person's arm and timing, the ball a few px; variation.py), trial k's drawn "
                "from default_rng([seed, k, variation.STREAM])"})
    width_px: int = field(default=320, metadata={"help": "camera image width"})
    height_px: int = field(default=240, metadata={"help": "camera image height"})
    msaa_samples: int = field(default=0, metadata={"help": "offscreen multisampling (0: off, fastest)"})
    frame_rate_hz: float = field(default=30.0, metadata={
        "help": "camera frames per second of sim time (and of wall time in real time)"})
    clock: str = field(default="realtime", metadata={"help": "realtime or lockstep"})
    lockstep_timeout_s: float = field(default=2.0, metadata={"help": "resend a frame after this long unacked"})
    ack_service: str = field(default=ACK.publisher, metadata={
        "help": "whose StepAck counts ('' for any; default: the ack topic's publisher in proto)"})
    max_frames: int = field(default=0, metadata={"help": "frames per trial (0: from the duration)"})
    trials: int = field(default=0, metadata={"help": "trials to run, then stop (0: loop forever)"})
    end_after_saccade_s: float | None = field(
        default=None, metadata={"help": "end a trial this long after its first saccade (None: run the whole trial)"})
    semicircle_radius_px: float = field(default=80.0, metadata={"help": "motor control: semicircle radius"})
    min_saccade_interval_s: float = field(default=0.2, metadata={"help": "reject saccades sooner than this"})
    object_snap_tol_rad: float = field(
        default=0.35, metadata={"help": "aim at the seen object within this angle of a command (0: semicircle only)"})
    objects_wait_s: float = field(
        default=0.2, metadata={"help": "lock-step: wait this long for the command frame's objects"})
    stages: tuple[str, ...] = field(default=(), metadata={
        "help": "stages that answer frames whose ready tokens the first trial waits for (deixis up names the ones "
                "it starts: perception, features, gesture_nets, fields); empty: none"})
    wait_for_stages_s: float = field(default=180.0, metadata={
        "help": "wait this long at most for `stages` before the first trial, then run without the missing ones "
                "(0: do not wait)"})

    renamed: ClassVar[dict[str, str]] = {"width": "width_px", "height": "height_px", "fps": "frame_rate_hz"}

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.clock not in CLOCKS:
            raise ValueError(f"clock must be one of {CLOCKS}, got {self.clock!r}")
        if not (math.isfinite(self.objects_wait_s) and self.objects_wait_s >= 0):
            raise ValueError(f"objects_wait_s must be >= 0, got {self.objects_wait_s!r}")
        if not (math.isfinite(self.wait_for_stages_s) and self.wait_for_stages_s >= 0):
            raise ValueError(f"wait_for_stages_s must be >= 0 (0: do not wait), got {self.wait_for_stages_s!r}")
        bad = [s for s in self.stages if not s or "/" in s or "*" in s]
        if bad:
            raise ValueError(f"stages must be plain service names, got {bad!r}")
        for name in ("frame_rate_hz", "lockstep_timeout_s"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"{name} must be > 0, got {v!r}")
        if not (math.isfinite(self.vary_scene) and 0.0 <= self.vary_scene <= 1.0):
            raise ValueError(f"vary_scene must be in [0, 1] (0: off), got {self.vary_scene!r}")
        if self.max_frames < 0 or self.trials < 0:
            raise ValueError("max_frames and trials must be >= 0")
        if self.end_after_saccade_s is not None and not (math.isfinite(self.end_after_saccade_s)
                                                         and self.end_after_saccade_s >= 0):
            raise ValueError(f"end_after_saccade_s must be >= 0, got {self.end_after_saccade_s!r}")
        self.motor_config()
        self.load()

    def pace(self) -> Pace:
        """The loop's settings, for the driver."""
        return Pace(self.frame_rate_hz, self.clock, self.lockstep_timeout_s, self.ack_service, self.max_frames,
                    self.trials, self.end_after_saccade_s, self.objects_wait_s)

    def motor_config(self) -> MotorConfig:
        return MotorConfig(semicircle_radius_px=self.semicircle_radius_px,
                           min_saccade_interval_s=self.min_saccade_interval_s,
                           object_snap_tol_rad=self.object_snap_tol_rad)

    def load(self) -> Scenario:
        """The scenario with this config's overrides (raises ValueError on a bad one)."""
        over: dict[str, Any] = {"ball_angle_rad": self.ball_angle_rad, "onset_s": self.onset_s,
                                "transport_s": self.transport_s, "duration_s": self.duration_s, "hold_s": self.hold_s,
                                "ball_distance_px": self.ball_distance_px,
                                "camera_noise_sigma": self.camera_noise_sigma, "cue.kind": self.cue or None,
                                "cue.soa_s": self.soa_s}
        if self.pointed_angle_rad is not None:
            over["pointed_angle_rad"] = self.pointed_angle_rad
            base = load_scenario(self.scenario)
            if base.target == "ball":
                over["target"] = "table"
            if base.gesture != "point":
                over["gesture"] = "point"
        return load_scenario(self.scenario, **over)


class RobotSimService(Service):
    """The simulated robot: camera frames, eye state and ground truth out; saccade commands in.

    The loop's rules live in the pure TrialDriver (driver.py); this shell feeds it the bus's acks and commands,
    publishes its frames and turns what it drops or refuses into the bus's counters and rate-limited warnings.
    """

    name = "robot_sim"
    config_cls = RobotSimConfig
    publishes = (CAMERA, GAZE, TRUTH)
    subscribes = ((ACK, SACCADE), OBJECTS)  # fields' two keys through one ordered subscriber
    config: RobotSimConfig

    def setup(self) -> None:
        cfg = self.config
        self.scenario = cfg.load()
        self.run_id = new_run_id()  # a restarted robot_sim counts trials from 0 again: its run id says so
        self._sim: Simulation | None = None
        lossless = cfg.clock == "lockstep"  # one frame in flight: losing it would change the run, not just lag it
        self.cam_out = self.bus.publisher(CAMERA, lossless)
        self.gaze_out = self.bus.publisher(GAZE, lossless)
        self.truth_out = self.bus.publisher(TRUTH)
        self.sightings = Sightings()
        self.waiting_for: list[str] = []  # the stages the first trial still waits for (info: waiting_for_stages)
        self.without: list[str] = []  # the stages it gave up waiting for
        self.driver = TrialDriver(cfg.pace(), self, self.run_id, self.stopping, self.sightings, log=self.log)
        # One ordered subscription for both of the fields service's keys, so a saccade and the ack that follows
        # it arrive on one thread in the order they were published (two callbacks would race).
        self.bus.subscribe_ordered((ACK, SACCADE), self._on_fields)
        self.bus.subscribe(OBJECTS, lambda msg: self.sightings.put(msg.stamp, msg.objects))

    @property
    def trial(self) -> int:
        return self.driver.trial

    @property
    def seq(self) -> int:
        return self.driver.seq

    @property
    def resends(self) -> int:
        return self.driver.resends

    @property
    def stale(self) -> int:
        return self.driver.stale

    def _on_fields(self, msg: StepAck | SaccadeCommand) -> None:
        if isinstance(msg, StepAck):
            self.driver.offer_ack(msg)
        else:
            self.driver.offer_saccade(msg)

    def info(self) -> dict[str, Any]:
        out = super().info()
        sim = self._sim
        out.update(trial=self.trial, seq=self.seq, resends=self.resends, stale_saccades=self.stale,
                   scenario=self.scenario.name, clock=self.config.clock, saccades=dict(sim.motor.counts) if sim else {},
                   waiting_for_stages=list(self.waiting_for), ran_without_stages=list(self.without))
        return out

    def stages_live(self) -> set[str]:
        """The names of the stages holding their ready token now (they answer, not merely run)."""
        prefix = ready_key("", self.bus.prefix)
        names = set()
        for reply in self.bus.session.liveliness().get(ready_key("*", self.bus.prefix), timeout=1.0):
            if reply.ok is not None:
                names.add(str(reply.ok.key_expr)[len(prefix):])
        return names

    def wait_for_stages(self) -> None:
        """Hold the first trial until every configured stage is ready, or `wait_for_stages_s` has passed."""
        cfg = self.config
        if not cfg.stages or cfg.wait_for_stages_s <= 0:
            return
        deadline = time.monotonic() + cfg.wait_for_stages_s
        self.waiting_for = list(cfg.stages)
        self.log.info("robot_sim: the first trial waits up to %g s for %s", cfg.wait_for_stages_s,
                      ", ".join(cfg.stages))
        t0 = time.monotonic()
        while not self.stopping.is_set():
            live = self.stages_live()
            self.waiting_for = [s for s in cfg.stages if s not in live]
            if not self.waiting_for:
                self.log.info("robot_sim: %s ready after %.1f s; the first trial starts", ", ".join(cfg.stages),
                              time.monotonic() - t0)
                return
            if time.monotonic() >= deadline:
                break
            self.stopping.wait(0.25)
        if self.stopping.is_set():
            return
        self.without, self.waiting_for = self.waiting_for, []
        self.log.warning("robot_sim runs without %s: not ready after %g s (wait_for_stages_s); its frames go "
                         "unanswered by them", ", ".join(self.without), cfg.wait_for_stages_s)

    def run(self) -> None:
        cfg = self.config
        sim = self._sim = Simulation(self.scenario, cfg.width_px, cfg.height_px, cfg.seed, cfg.motor_config(),
                                     cfg.msaa_samples)
        try:
            self.wait_for_stages()
            if self.stopping.is_set():
                return
            self.driver.run(sim, sim.seed, self.scenario.duration_s, self.scenario.name,
                            self._vary(sim) if cfg.vary_scene > 0 else None)
        finally:
            sim.close()

    def _vary(self, sim: Simulation) -> Callable[[int], None]:
        """The driver's before-trial hook under vary_scene: trial k shows the scenario varied by its own draw
        (variation.py), seeded by the run's base seed so that trial k's scene is the same in every run."""
        base, level = sim.seed, self.config.vary_scene

        def put(k: int) -> None:
            scene = variation.vary(self.scenario, base, k, level)
            sim.load(scene, base + k)
            self.log.info("trial %d: scene varied at level %g: %s", k, level,
                          ", ".join(f"{n} {v:.3g}" for n, v in variation.summary(self.scenario, scene).items()))
        return put

    # The driver's outlet: its frames onto the bus, what it drops or refuses into the bus's counters.

    def send(self, frame: Frame) -> None:
        self.cam_out.put(frame.camera)
        self.gaze_out.put(frame.gaze)
        self.truth_out.put(frame.truth)

    def dropped(self, cmd: SaccadeCommand, driver: TrialDriver) -> None:
        """Count a command of another trial (or of a frame not sent yet); one log line per period at most."""
        self.bus.counters.add(self.bus.key(SACCADE), "skipped")
        self.bus.rejections.warning(
            "saccade:stale", f"dropped stale saccades (latest stamped trial {cmd.stamp.trial} seq {cmd.stamp.seq}; "
                             f"now trial {driver.trial} seq {driver.seq}; {driver.stale} in all)")

    def refused(self, cmd: SaccadeCommand, result: SaccadeResult) -> None:
        self.bus.counters.add(self.bus.key(SACCADE), "rejected")
        self.bus.rejections.warning(f"saccade:{result.reason}", f"saccade {cmd.angle_rad!r} rejected: {result.reason}")
