"""The fields service: objects and pointing estimates in; saccade commands, activations and acks out.

The integration rules (model time from the inputs' stamps, holding inputs between frames, the timeout for an
input that never comes, the new-trial rule) live in `driver.FrameDriver`; this shell only wires it to the bus
and serves the live parameters on `<prefix>/fields/params`:

    request {}                          -> {"model", "variant", "trial", "step", "params": {name: value}, "live"}
    request {"set": {"c_pa": 5.5}}      -> the same, after the change (any unknown name or bad value: an error)

Every parameter of the model file may change live: the model is rebuilt and swapped into the simulator, which
keeps its state.
"""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass, field
from typing import Any

from deixis_proto import (
    ACK,
    ACTIVATION,
    GAZE,
    OBJECTS,
    POINTING,
    SACCADE,
    FieldActivation,
    SaccadeCommand,
    StepAck,
)
from deixis_runtime import Service, ServiceConfig

from ..retina import CAMERA_FOVY_DEG
from ..retina_driver import RetinaDriver, RetinaOutput, is_2d
from ..spec import ModelSpec, ProtocolSpec
from ..trial import LiveTrial, TrialSetup
from .driver import FrameDriver, FrameOutput, FrameRules
from .eyes import EyeRules


@dataclass(frozen=True)
class FieldsConfig(ServiceConfig):
    """Which model runs, its seed, and the rules of frame-driven integration."""

    model: str = field(default="paper", metadata={"help": "shipped model name (paper, iowa) or model file"})
    variant: str = field(default="", metadata={"help": "model variant (IOWA: age in months); empty: the file's"})
    protocol_file: str = field(default="", metadata={"help": "protocol file; empty: the model's own"})
    seed: int = field(default=0, metadata={"help": "noise seed; trial k uses default_rng([seed, k])"})
    input_timeout_s: float = field(default=0.5, metadata={
        "help": "wait this long for the missing input of a frame, then go on with the held value"})
    activation_every_steps: int = field(default=0, metadata={
        "help": "publish activations every N model steps; 0: once per frame"})
    record_path: str = field(default="", metadata={
        "help": "write the inputs used per step interval to this JSON file ('{trial}' is replaced)"})
    use_strengths: bool = field(default=False, metadata={
        "help": "scale each pointing Gaussian by the network's strength (default: 1, as calibrated)"})
    object_name: str = field(default="", metadata={
        "help": "only objects of this name are the visual input (empty: every object seen)"})
    max_gap_steps: int = field(default=5000, metadata={
        "help": "a jump in sim time beyond this many steps is skipped, not integrated"})
    saccade_settle_s: float = field(default=0.15, metadata={
        "help": "without the robot's eye state: inputs are off from a saccade's onset until this long (sim time) "
                "after its frame (eyes.py)"})
    max_flight_s: float = field(default=1.0, metadata={
        "help": "with the robot's eye state: stop waiting for the eyes to land this long after the saccade"})
    fovea_radius_px: float = field(default=16.0, metadata={
        "help": "an object this near the image centre is at fixation: it drives the fixation node (0: off)"})
    fixation_level: float = field(default=7.0, metadata={"help": "the fixation node's drive I_x for it (IOWA: 7)"})
    release_fields: str = field(default="p,ptr", metadata={
        "help": "fields set back to rest when the eyes land (comma-separated; empty: none)"})
    pointed_fixation_tol_rad: float = field(default=0.35, metadata={
        "help": "pointing within this of the fixated object's angle points at the fovea (eyes.py, point at the fovea)"})
    motion_disengages: bool = field(default=True, metadata={
        "help": "a hand the flow network sees moving to another place withdraws the fixation drive "
                "(eyes.py, motion disengages)"})
    point_engages: bool = field(default=True, metadata={
        "help": "a held point at the object the eyes are on lowers the gaze-change drive (eyes.py, point engages)"})
    joint_gaze_drive: float = field(default=2.0, metadata={
        "help": "the gaze-change node's drive I_g meanwhile (the protocol's tonic drive: 4)"})
    camera_fovy_deg: float = field(default=CAMERA_FOVY_DEG, metadata={
        "help": "a 2-D model (retina): the eye camera's vertical field of view, which with the frame's height "
                "gives the focal length that turns pixels into degrees (robot_sim's eye: 50)"})

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.input_timeout_s <= 0:
            raise ValueError("input_timeout_s must be > 0")
        if self.activation_every_steps < 0:
            raise ValueError("activation_every_steps must be >= 0")
        if self.max_gap_steps < 1:
            raise ValueError("max_gap_steps must be >= 1")
        self.eyes()
        self.load()  # a bad model or protocol file is a config error, named, before anything starts

    def eyes(self) -> EyeRules:
        """The rules around saccades (ValueError naming the setting when one is bad)."""
        names = tuple(n.strip() for n in self.release_fields.split(",") if n.strip())
        return EyeRules(self.saccade_settle_s, self.fovea_radius_px, self.fixation_level, names, self.max_flight_s,
                        self.pointed_fixation_tol_rad, self.motion_disengages, self.point_engages,
                        self.joint_gaze_drive)

    def load(self) -> tuple[ModelSpec, ProtocolSpec]:
        """The model and its protocol file, validated (SpecError is a ValueError naming the key)."""
        model = ModelSpec.load(self.model, variant=self.variant or None)
        default = model.source.replace(".toml", ".protocol.toml") if model.source.endswith(".toml") else self.model
        return model, ProtocolSpec.load(self.protocol_file or default)


class FieldsService(Service):
    """OBJECTS + POINTING -> SACCADE, ACTIVATION, ACK; parameters on a queryable."""

    name = "fields"
    config_cls = FieldsConfig
    publishes = (SACCADE, ACTIVATION, ACK)
    subscribes = (OBJECTS, POINTING, GAZE)
    config: FieldsConfig

    def setup(self) -> None:
        cfg = self.config
        model, protocols = cfg.load()
        resolved, eyes = model.resolve(), cfg.eyes()
        missing = [k for k in ("object", "edge", "flow") if k not in resolved["inputs"]]
        if missing:
            self.log.warning("model %s has no input(s) %s: those messages are ignored", model.name, missing)
        absent = [n for n in eyes.release if n not in resolved["elements"]]
        setup = TrialSetup(model, protocols, cfg.seed, first_saccade=False)
        if absent and not is_2d(setup):
            self.log.warning("release_fields %s are not elements of model %s: not released", absent, model.name)
        rules = FrameRules(input_timeout_s=cfg.input_timeout_s, activation_every_steps=cfg.activation_every_steps,
                           record_path=cfg.record_path, use_strengths=cfg.use_strengths, object_name=cfg.object_name,
                           max_gap_steps=cfg.max_gap_steps)
        if is_2d(setup):  # a 2-D retinotopic model: its own inputs, commands and remapping (retina_driver.py)
            if cfg.record_path:
                self.log.warning("record_path: inputs are not recorded for a 2-D model (%s)", model.name)
            self.driver: FrameDriver = RetinaDriver(setup, rules, eyes=eyes, fovy_deg=cfg.camera_fovy_deg)
            self.log.info("model %s is 2-D: retinotopic inputs, 2-D saccade targets, remapping (eyes.py's rules "
                          "other than suppression until landing are not used)", model.name)
        else:
            self.driver = FrameDriver(setup, rules, eyes=eyes)
        self.wake = threading.Event()
        self.frames = 0
        self.saccades = 0
        self.timeouts = 0
        self.integration_errors = 0
        self.sacc_out = self.bus.publisher(SACCADE)
        self.act_out = self.bus.publisher(ACTIVATION)
        self.ack_out = self.bus.publisher(ACK)
        self.bus.subscribe(OBJECTS, self._on_input)
        self.bus.subscribe(POINTING, self._on_input)
        self.bus.subscribe(GAZE, self._on_gaze)

    def warm_up(self) -> None:
        """Build an engine and take one step on a trial of its own before saying ready: the first step loads (or
        compiles) the jitted step, which after a restart kept the first acknowledgement 9-16 s behind the alive
        token under load. A trial of its own, so that the driver's trial, its noise and its step are untouched."""
        t0 = time.monotonic()
        LiveTrial(self.driver.setup, trial=0).advance(1)
        self.log.info("engine warmed up (one step) in %.2f s", time.monotonic() - t0)

    @classmethod
    def prewarm(cls) -> None:
        """In a warm spare: one step of the default model, which loads the jitted step (its code is the same for
        every model), so that a fields promoted after a crash is ready about as soon as it is alive (its warm_up
        took 5.9-6.7 s after a kill at a load of 11-27 without this)."""
        model, protocols = FieldsConfig().load()
        LiveTrial(TrialSetup(model, protocols, 0, first_saccade=False), trial=0).advance(1)

    def _on_input(self, msg: Any) -> None:
        self.driver.offer(msg)
        self.wake.set()

    def _on_gaze(self, msg: Any) -> None:
        self.driver.offer(msg)
        self.wake.set()  # it may complete a frame that waits for it

    def run(self) -> None:
        tick = min(0.05, self.config.input_timeout_s / 4)
        while not self.stopping.is_set():
            self.wake.wait(tick)
            self.wake.clear()
            for frame in self.driver.ready():
                if self.stopping.is_set():  # a backlog under load is not worth a slow stop: it would be dropped anyway
                    break
                try:
                    self._publish(self.driver.process(frame))
                except Exception as exc:  # never stall lock-step: the frame is acknowledged at the current step
                    self.integration_errors += 1
                    self.bus.rejections.warning(f"integrate:{type(exc).__name__}",
                                                f"frame {frame.stamp.key} could not be integrated ({exc!r}); "
                                                f"skipped ({self.integration_errors} so far)")
                    self.ack_out.put(StepAck(stamp=frame.stamp, service="fields",
                                             model_step=self.driver.trial.step))

    def _publish(self, out: FrameOutput) -> None:
        self.frames += 1
        if out.timed_out:
            self.timeouts += 1
            self.log.debug("frame %d: an input timed out, held values used", out.stamp.seq)
        if out.new_trial:
            self.log.info("new trial %d at frame %d", out.trial, out.stamp.seq)
        if isinstance(out, RetinaOutput) and isinstance(self.driver, RetinaDriver):
            self._publish_2d(out, self.driver)
            return
        for ev in out.saccades:
            self.saccades += 1
            self.log.info("saccade: onset step %d, angle %.3f rad (trial %d)", ev.onset, ev.landing, out.trial)
            self.sacc_out.put(SaccadeCommand(stamp=out.stamp, angle_rad=ev.landing, onset_step=ev.onset))
        eng = self.driver.trial.engine
        for step, act in out.snapshots:
            self.act_out.put(FieldActivation(
                stamp=out.stamp, step=step, x_min_rad=eng.x_min, x_max_rad=eng.x_max, samples=eng.n,
                fields={k: act[k].tolist() for k in eng.fields},
                nodes={k: float(act[k][0]) for k in eng.nodes}))
        self.ack_out.put(StepAck(stamp=out.stamp, service="fields", model_step=out.model_step))

    def _publish_2d(self, out: RetinaOutput, driver: RetinaDriver) -> None:
        """A 2-D model's frame: each command with its 2-D target, the activations, the ack."""
        for cmd in out.commands:
            self.saccades += 1
            assert cmd.target_deg is not None
            self.log.info("saccade: onset step %d, target (%.2f, %.2f) deg, angle %.3f rad (trial %d)",
                          cmd.onset_step, cmd.target_deg[0], cmd.target_deg[1], cmd.angle_rad, out.trial)
            self.sacc_out.put(cmd)
        for step, act in out.snapshots:
            self.act_out.put(driver.activation(out.stamp, step, act))
        self.ack_out.put(StepAck(stamp=out.stamp, service="fields", model_step=out.model_step))

    def params(self) -> dict[str, Any]:
        """The model's live parameters, and (read-only) which model, trial and step they apply to."""
        model = self.driver.trial.model
        return {**self.driver.params(), "model": model.name, "variant": model.variant or "",
                "trial": self.driver.trial_no, "step": self.driver.trial.step}

    def live_params(self) -> tuple[str, ...]:
        """Every model parameter: kernels and patterns recompile, the state is kept."""
        return tuple(self.driver.params())

    def set_params(self, changes: dict[str, Any]) -> None:
        for name, value in changes.items():
            if isinstance(value, bool) or not isinstance(value, int | float):
                raise ValueError(f"{name}: value must be a number, got {value!r}")
        self.driver.set_params(changes)  # validated and atomic: a refused set changes nothing
        self.log.info("parameters changed live: %s", changes)

    def info(self) -> dict[str, Any]:
        base = super().info()
        base.update(noise_method=self.driver.trial.engine.noise_method,
                    frames=self.frames, saccades=self.saccades, input_timeouts=self.timeouts,
                    trial=self.driver.trial_no, model_step=self.driver.trial.step,
                    late_inputs_dropped=self.driver.dropped, shed_frames=self.driver.shed,
                    skipped_steps=self.driver.skipped_steps,
                    stale_trial=self.driver.stale_trial, trial_jumps=self.driver.trial_jumps,
                    source_runs=self.driver.source_runs.restarts,
                    integration_errors=self.integration_errors,
                    landings=self.driver.flight.landings, flight_timeouts=self.driver.flight.timeouts,
                    foveated_frames=self.driver.foveated_frames)
        return base
