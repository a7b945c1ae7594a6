"""Frame-driven integration of a 2-D retinotopic model (retina.toml): the fields service's driver for `retina`.

Why a driver of its own: the paper model's driver (driver.py) and its eyes' rules (eyes.py) exist because a
polar angle around the image centre cannot be remapped and makes the fovea a direction. Over azimuth x
elevation both go away, so this driver keeps driver.py's frame bookkeeping (complete frames, timeouts, shedding,
trials by id, the source's runs, live parameters: inherited unchanged) and replaces what it does with a frame:

* **Retinotopic inputs.** Every seen object (or those named `object_name`) is one 2-D Gaussian of the `object`
  input at its place in degrees from the line of sight: perception's `px` relative to the image centre, through
  the camera's focal length (retina.image_to_degrees). The image centre is read from the frame itself:
  perception measures each object's `angle_rad` and `distance_px` around the centre of the frame it saw, so
  px − distance·(cos, −sin)(angle) is that centre whatever the frame's size; the focal length is
  (H/2)/tan(fovy/2) with H = 2·cy + 1 and the camera's vertical field of view (`fovy_deg`, robot_sim's eye:
  50 degrees). A foveated object is an input like any other: the model's foveal coupling p → x makes it
  fixation (no `distance_px` rule).
* **Pointing as rays.** Each network's angle that is not None is a `ray` input from the hand's place (the
  fovea of the features, centred on the frame's `ahead_px`; without one, the image centre) in the pointed
  direction, the direction taken in degree space (a step of 40 px along the pointed image direction, both
  ends in degrees), so the ray crosses the pointed object's perception peak.
* **A saccade** (a RetinaSaccade at onset) is a command to the motor field's 2-D target (`command`:
  `target_deg` = (landing, landing_y), `angle_rad` its polar angle around `ahead_px`), which robot_sim aims at
  with no snap. At the same frame the fields in `remap` (p and ptr) are shifted by the saccade vector
  (RetinaEngine.remap: what was at q is at q − v once the eyes moved by v), predictive remapping in the sense
  of Duhamel, Colby & Goldberg (1992), so a peak stays on the object it was about instead of being released.
  The attention and motor fields need nothing: the reset node inhibits both during every saccade.
* **Saccadic suppression is the sensor's**: from the onset until the robot's eyes have landed (eyes.Flight,
  the same reading of the robot's eye state as the paper's driver), the live inputs are off. Why: a frame taken
  while the eyes move shows every object at a place between the old and the new view, which is neither the
  remapped field's nor the next one's; the retina sees nothing useful mid-flight, so it reports nothing. Inside
  the model's own saccade (r above threshold) the inputs are off anyway (`suppress_in_saccade` in the model
  file); the flight only covers the robot's lag behind the model.
  Tried instead: remapping only when the robot's eye state shows the commanded movement, the old view taken
  until then. Under load the robot took a command hundreds of ms of sim time after its frame, and meanwhile the
  model, seeing the ball where it was, decided the same saccade again and again (live: 2.7 saccades per
  congruent trial, 58 % of frames on the ball, against 1.0 and 100 % with the remap at the command; run 3 of
  docs/results/retina-live.md), so the remap stays at the command.
* **A hand that moves is an input where it moves**: while the flow network reports a direction (the hand is
  moving), the model's `hand_motion` input (retina.toml: a 2-D Gaussian in the motion field m) is on at the
  hand's place, the same place the rays start from. What it does is the model's: m's output outside the fovea
  drives g and inhibits x, and m habituates (the node hab), so a new movement away from what is fixated
  disengages fixation and a hand moving where the eyes look, or a motion held on, does not. Why a place and not
  a level: the earlier input, a level into g while the flow network reported (IOWA's tone held on while the
  hand moved), also fired while the eyes looked at the moving hand, before the first saccade, and made the
  incongruent scene's saccade 250 steps sooner through the pipeline than the model alone
  (docs/results/retina-experiment.md). A model without the input gets none.

None of eyes.py's other rules is used: no release, no fixation by distance, no point at the fovea (a ray from
the hand through the fixated object passes through the fovea by geometry), no gaze-drive change. Record mode is
not offered for a 2-D model (the recorded form is the 1-D one): a record_path is ignored, and the service says so.
"""

from __future__ import annotations

import dataclasses
import logging
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import cast

import numpy as np

from deixis_proto import DetectedObject, FieldActivation, Objects, PointingEstimate, SaccadeCommand, Stamp

from .builder import MS_PER_S
from .retina import CAMERA_FOVY_DEG, CAMERA_HEIGHT_PX, image_to_degrees
from .retina_engine import RetinaEngine
from .service.driver import FrameDriver, FrameOutput, FrameRules, _Pending
from .service.eyes import EyeRules
from .simulator import SaccadeEvent
from .spec import Stimulus
from .trial import TrialSetup

# robot_sim's eye camera as shipped (320 x 240): the image centre taken until a frame's objects say otherwise
DEFAULT_CENTRE_PX = ((320 - 1) / 2.0, (CAMERA_HEIGHT_PX - 1) / 2.0)
RAY_STEP_PX = 40.0  # the step along a pointed image direction whose ends give the ray's direction in degrees
REMAP = ("p", "ptr")

log = logging.getLogger(__name__)


def is_2d(setup: TrialSetup) -> bool:
    """Whether the model's space is 2-D (a `samples_y`): then the fields service drives it with RetinaDriver."""
    return bool(setup.model.data["space"].get("samples_y"))


@dataclass
class ImageGeometry:
    """Where the line of sight falls in the image (its centre, pixels, y down) and the focal length (pixels)."""

    fovy_deg: float = CAMERA_FOVY_DEG
    centre_px: tuple[float, float] = DEFAULT_CENTRE_PX
    from_frame: bool = False  # whether the centre came from a frame's objects (else the default camera's)

    @property
    def focal_px(self) -> float:
        height = 2.0 * self.centre_px[1] + 1.0
        return (height / 2.0) / math.tan(math.radians(self.fovy_deg) / 2.0)

    def see(self, objects: Sequence[DetectedObject]) -> None:
        """Take the image centre from an object perception placed around it (angle and distance from the centre
        of the frame it saw)."""
        for o in objects:
            if o.distance_px is not None:
                a, d = o.angle_rad, o.distance_px
                self.centre_px = (o.px[0] - d * math.cos(a), o.px[1] + d * math.sin(a))
                self.from_frame = True
                return

    def degrees(self, px: tuple[float, float]) -> tuple[float, float]:
        """A pixel as (azimuth, elevation) in degrees from the line of sight."""
        return image_to_degrees(px[0] - self.centre_px[0], self.centre_px[1] - px[1], self.focal_px)

    def pixel(self, deg: tuple[float, float]) -> tuple[float, float]:
        """(azimuth, elevation) as a pixel: x = cx + f·tan(az), y = cy − f·tan(el) (proto's target_deg)."""
        f = self.focal_px
        return (self.centre_px[0] + f * math.tan(math.radians(deg[0])),
                self.centre_px[1] - f * math.tan(math.radians(deg[1])))

    def direction(self, origin_px: tuple[float, float], image_angle: float) -> float:
        """A pointed image direction (y up) from `origin_px`, as a direction in degree space."""
        x0, y0 = self.degrees(origin_px)
        x1, y1 = self.degrees((origin_px[0] + RAY_STEP_PX * math.cos(image_angle),
                               origin_px[1] - RAY_STEP_PX * math.sin(image_angle)))
        return math.atan2(y1 - y0, x1 - x0)


@dataclass
class RetinaOutput(FrameOutput):
    """A frame's output, with the saccade commands' 2-D targets and the remaps it made."""

    commands: list[SaccadeCommand] = field(default_factory=list)
    remaps: list[tuple[float, float]] = field(default_factory=list)


class RetinaDriver(FrameDriver):
    """FrameDriver's bookkeeping, a 2-D model's inputs, commands and remapping (the module docstring)."""

    def __init__(self, setup: TrialSetup, rules: FrameRules | None = None, eyes: EyeRules | None = None,
                 clock: Callable[[], float] = time.monotonic, fovy_deg: float = CAMERA_FOVY_DEG,
                 remap: Sequence[str] = REMAP) -> None:
        rules = dataclasses.replace(rules or FrameRules(), record_path="")  # not offered in 2-D (the module docstring)
        super().__init__(setup, rules, eyes, clock)
        if not (math.isfinite(fovy_deg) and 0 < fovy_deg < 180):
            raise ValueError(f"fovy_deg must lie in ]0, 180[, got {fovy_deg!r}")
        eng = self.trial.engine
        self.remap_fields = tuple(n for n in remap if n in eng.fields)
        self.geometry = ImageGeometry(fovy_deg)
        self.motion = "hand_motion" in eng.inputs_spec
        self.stimuli: list[Stimulus] = []
        self.commands = 0

    @property
    def engine(self) -> RetinaEngine:
        """The live trial's engine, a 2-D one."""
        return cast(RetinaEngine, self.trial.engine)

    # ------------------------------------------------------------------ frames
    def process(self, p: _Pending) -> RetinaOutput:
        """Integrate through frame `p`, command and remap at each saccade, then take its inputs."""
        with self.lock:
            eng = self.engine
            step = round(p.stamp.sim_time_s * MS_PER_S / eng.dt)
            if self.last_key is not None and p.stamp.key <= self.last_key:  # overtaken while it waited
                self.dropped += 1
                return RetinaOutput(p.stamp, self.trial_no, self.trial.step)
            new_trial = p.stamp.trial != self.trial_no or self._restarted
            self._restarted = False
            if new_trial:
                self.trial_no = p.stamp.trial
                self.trial.reset(seed=self.setup.seed, trial=self.trial_no)
                self.flight.reset()
                self.stimuli = []
            self.last_key = p.stamp.key
            out = RetinaOutput(p.stamp, self.trial_no, step, new_trial=new_trial,
                               timed_out=p.objects is None or p.pointing is None)
            if step - self.trial.step > self.rules.max_gap_steps:
                self.skipped_steps += step - self.trial.step - self.rules.max_gap_steps
                eng.t = step - self.rules.max_gap_steps
            every = self.rules.activation_every_steps
            while self.trial.step < step:
                n = min(every if every > 0 else step, step - self.trial.step)
                out.saccades += [e for e in self.trial.advance(n) if e.offset is None]
                if every > 0:
                    out.snapshots.append((self.trial.step, self.trial.activations()))
            if every <= 0:
                out.snapshots.append((self.trial.step, self.trial.activations()))
            gaze = self.gazes.pop(p.stamp.key, None)
            for k in [k for k in self.gazes if k < p.stamp.key]:
                del self.gazes[k]
            newest = self.gazes[max(self.gazes)] if self.gazes else gaze
            if gaze is not None and gaze.ahead_px is not None:
                self.ahead_px = (float(gaze.ahead_px[0]), float(gaze.ahead_px[1]))
            if out.saccades:
                for e in out.saccades:  # the eyes go by each vector (one, in practice, per frame)
                    out.commands.append(self.command(p.stamp, e))
                    v = self.target(e)
                    eng.remap(self.remap_fields, v[0], v[1])
                    out.remaps.append(v)
                self.flight.start(p.stamp.sim_time_s, out.commands[-1].angle_rad)
            elif self.flight.landed(p.stamp.sim_time_s, bool(eng.in_sacc[0]), gaze, self.gaze_known, newest):
                out.landed = True
            if self.flight.moving:  # saccadic suppression: the sensor reports nothing while the eyes move
                self._set([])
            else:
                self._take_inputs(p)
            out.model_step = self.trial.step
            if log.isEnabledFor(logging.DEBUG):
                self._trace(p.stamp, out)
            return out

    def _trace(self, stamp: Stamp, out: RetinaOutput) -> None:
        """One DEBUG line a frame (why: the live loop's failures are read from what the model saw and did, frame
        by frame): the step, the inputs, the nodes' outputs and where the attention field peaks."""
        eng = self.engine
        a = eng.U[0, eng.fields.index("a")]
        iy, ix = np.unravel_index(int(np.argmax(a)), a.shape)
        nodes = " ".join(f"{k}={1.0 / (1.0 + math.exp(-eng.betaN[i] * eng.V[0, i])):.2f}"
                         for i, k in enumerate(eng.nodes))
        ins = " ".join(f"{s.input}({s.position:.1f},{s.y:.1f}"
                       + (f",{math.degrees(s.direction):.0f}d" if s.input in ("edge", "flow") else "") + ")"
                       for s in self.stimuli)
        log.debug("trace trial %d seq %d t %.3f step %d %s a_max %.2f at (%.0f, %.0f) cmd %s | %s", self.trial_no,
                  stamp.seq, stamp.sim_time_s, self.trial.step, nodes, float(a.max()), eng.grid.xs[ix],
                  eng.grid.ys[iy], [c.target_deg for c in out.commands], ins)

    def _take_inputs(self, p: _Pending) -> None:
        """The frame's objects and pointing as stimuli (a missing message keeps its part as it was)."""
        objects = [s for s in self.stimuli if s.input == "object"]
        rest = [s for s in self.stimuli if s.input != "object"]
        if p.objects is not None:
            objects = self._objects(p.objects)
        if p.pointing is not None:
            rest = self._pointing(p.pointing)
        self._set(objects + rest)

    def _objects(self, msg: Objects) -> list[Stimulus]:
        objs = [o for o in msg.objects if not self.rules.object_name or o.name == self.rules.object_name]
        self.geometry.see(msg.objects)
        out = []
        for o in objs:
            az, el = self.geometry.degrees((float(o.px[0]), float(o.px[1])))
            out.append(Stimulus("object", az, 1.0, y=el))
        return out

    def _pointing(self, m: PointingEstimate) -> list[Stimulus]:
        if not m.gesture:
            return []
        hand = self.ahead_px if self.ahead_px is not None else self.geometry.centre_px
        hx, hy = self.geometry.degrees(hand)
        out = []
        for name, angle, strength in (("edge", m.edge_angle_rad, m.edge_strength),
                                      ("flow", m.flow_angle_rad, m.flow_strength)):
            if angle is None:
                continue
            s = strength if self.rules.use_strengths else 1.0
            out.append(Stimulus(name, hx, s, y=hy, direction=self.geometry.direction(hand, angle)))
        if self.motion and m.flow_angle_rad is not None:  # the hand moves, where it is
            out.append(Stimulus("hand_motion", hx, 1.0, y=hy))
        return out

    def _set(self, stimuli: list[Stimulus]) -> None:
        known = self.trial.engine.inputs_spec
        self.stimuli = [s for s in stimuli if s.input in known]
        self.trial.engine.set_stimuli(list(self.trial.background) + self.stimuli)

    # ------------------------------------------------------------------ what the shell publishes
    @staticmethod
    def target(ev: SaccadeEvent) -> tuple[float, float]:
        """A saccade event's 2-D target (azimuth, elevation) in degrees."""
        return float(ev.landing), float(getattr(ev, "landing_y", 0.0))

    def angle_of(self, target_deg: tuple[float, float]) -> float:
        """The target's polar angle (y up) around `ahead_px` (the image centre without one), for 1-D readers."""
        tx, ty = self.geometry.pixel(target_deg)
        ax, ay = self.ahead_px if self.ahead_px is not None else self.geometry.centre_px
        return math.atan2(-(ty - ay), tx - ax)

    def command(self, stamp: Stamp, ev: SaccadeEvent) -> SaccadeCommand:
        """The saccade command for an onset: the 2-D target, and its angle around ahead_px."""
        target = self.target(ev)
        self.commands += 1
        return SaccadeCommand(stamp=stamp, angle_rad=self.angle_of(target), onset_step=ev.onset,
                              target_deg=target)

    def activation(self, stamp: Stamp, step: int, act: dict[str, np.ndarray]) -> FieldActivation:
        """A snapshot in the 1-D message: each field's maximum over elevation per azimuth sample (x in rad)."""
        eng = self.engine
        g = eng.grid
        return FieldActivation(
            stamp=stamp, step=step, x_min_rad=math.radians(g.x0), x_max_rad=math.radians(g.x1), samples=g.nx,
            fields={k: act[k].max(axis=0).tolist() for k in eng.fields},
            nodes={k: float(act[k][0]) for k in eng.nodes})
