"""The pure core of robot_sim: one trial of the scene, stepped, rendered and read back, with no bus.

Interface the team relies on (keep these names):
  sim = Simulation(scenario, width=320, height=240, seed=None)  # a Scenario, a built-in name or a TOML path
  sim.render() -> (H, W, 3) uint8 RGB of the left eye camera, now
  sim.advance(dt_s)                   # physics (the eyes' position servos) + the kinematic arm to t + dt
  sim.truth() -> dict                 # SceneTruth's fields except stamp
  sim.labels() -> dict                # more truth for datasets: actor, fingertip/wrist/elbow/target 3-D + px
  sim.eye_state() -> dict             # EyeState's fields except stamp
  sim.command_saccade(angle_rad, objects=()) -> SaccadeResult   # accepted (aimed at a seen object or the
                                      # semicircle), or the reason: nan / out_of_range / too_frequent
  sim.sim_time_s, sim.frame, sim.reset(seed=None), sim.load(scenario, seed=None), sim.close()

Why a class with no bus: the dataset builder renders thousands of gestures in worker processes, the tests
check geometry directly, and the service is a thin loop around it. One Simulation belongs to one thread at a
time: MuJoCo's offscreen GL context works only in the thread that made it, so the Renderer is created on the
first render() in the rendering thread (a render from another thread raises a clear error). `seed` (None:
the scenario's own) drives the clutter placement, the camera noise and the eye jitter; the same seed gives
the same frames. `msaa_samples` (default 0) is the offscreen multisampling: llvmpipe renders about twice as
fast without it, and the 1-px stair-steps it leaves are averaged away by the 24-px receptive fields.
"""

from __future__ import annotations

import math
import threading
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from .camera import Pinhole, angle_between_deg, image_angle
from .dressing import CAMERA, EYE_JOINTS, SCENE_GROUPS, camera_of, dress, load_model
from .dressing import rest_camera as _rest_camera
from .gesture import blend
from .layout import clutter_positions, plan
from .motor import (
    Aim,
    MotorConfig,
    MotorControl,
    SaccadeResult,
    SeenObject,
    aim_pixel,
    fixation_angles,
    target_pixel,
)
from .poser import Poser
from .scenario import Scenario, load_scenario
from .timeline import phase

MAX_SIZE = (1280, 960)


class Simulation:
    """One trial: MuJoCo model and data dressed for a scenario, a clock, the motor control."""

    def __init__(self, scenario: Scenario | str | Path = "congruent", width: int = 320, height: int = 240,
                 seed: int | None = None, motor: MotorConfig | None = None, msaa_samples: int = 0) -> None:
        if not (isinstance(width, int) and isinstance(height, int) and 16 <= width <= MAX_SIZE[0]
                and 16 <= height <= MAX_SIZE[1]):
            raise ValueError(f"width x height must be integers within 16x16..{MAX_SIZE[0]}x{MAX_SIZE[1]}, "
                             f"got {width!r}x{height!r}")
        self.scenario = scenario if isinstance(scenario, Scenario) else load_scenario(scenario)
        self.width, self.height = width, height
        if not (isinstance(msaa_samples, int) and 0 <= msaa_samples <= 16):
            raise ValueError(f"msaa_samples must be an integer in 0..16, got {msaa_samples!r}")
        self.msaa_samples = msaa_samples
        self.motor = MotorControl(motor or MotorConfig())
        self.model = load_model()
        self.data = mujoco.MjData(self.model)
        self._cam_id = self.model.camera(CAMERA).id
        self._head_id = self.model.body("head").id
        self._qadr = [int(self.model.joint(j).qposadr[0]) for j in EYE_JOINTS]
        self._vadr = [int(self.model.joint(j).dofadr[0]) for j in EYE_JOINTS]
        self._option = mujoco.MjvOption()
        self._option.geomgroup[:] = [1, 1, 1, 1, 0, 0]  # the robot's own head (group 4) stays invisible
        self._renderer: mujoco.Renderer | None = None
        self._render_thread: int | None = None
        self.reset(seed)

    # --- trial ---------------------------------------------------------------------------------------------
    def load(self, scenario: Scenario | str | Path, seed: int | None = None) -> None:
        """Switch to another scenario on the same model and renderer (about 20x cheaper than a new Simulation)."""
        self.scenario = scenario if isinstance(scenario, Scenario) else load_scenario(scenario)
        self.reset(seed)

    def reset(self, seed: int | None = None) -> None:
        """Back to t = 0 with the eyes at rest; `seed` None keeps the scenario's seed."""
        self.seed = int(self.scenario.seed if seed is None else seed)
        rng = np.random.default_rng([self.seed, 1])
        mujoco.mj_resetData(self.model, self.data)
        dress(self.model, self.scenario, rng)
        self.rest_camera = _rest_camera(self.model, self.data, self.width, self.height)
        self.layout = plan(self.rest_camera, self.scenario, rng)
        self._poser = Poser(self.model, self.scenario)
        clutter = clutter_positions(self.rest_camera, self.scenario, self.layout, rng)
        self._poser.static(self.data, self.layout, clutter, rng)
        self._targets = np.zeros(3)
        self.motor.reset()
        self._t = 0.0
        self.frame = 0
        self._pose_person()
        mujoco.mj_forward(self.model, self.data)

    @property
    def sim_time_s(self) -> float:
        """Trial time in seconds (the nominal time of the current frame; physics runs within a step of it)."""
        return self._t

    def advance(self, dt_s: float) -> None:
        """Run the eyes' physics and move the arm to t + dt_s."""
        if not (isinstance(dt_s, int | float) and math.isfinite(dt_s) and 0 < dt_s <= 10.0):
            raise ValueError(f"dt_s must be a finite number of seconds in ]0, 10], got {dt_s!r}")
        self._t += float(dt_s)
        self.frame += 1
        ts = self.model.opt.timestep
        steps = max(0, round((self._t - self.data.time) / ts))
        jitter = self.scenario.camera_jitter_rad
        if jitter > 0:
            j = np.random.default_rng([self.seed, 2, self._tick()]).normal(0.0, jitter, 2)
            self.data.ctrl[:] = self._targets + np.array([j[1], j[0], j[0]])
        else:
            self.data.ctrl[:] = self._targets
        for _ in range(steps):
            mujoco.mj_step(self.model, self.data)
        self._pose_person()
        mujoco.mj_forward(self.model, self.data)

    def _tick(self) -> int:
        """The trial time in microseconds: keys the per-frame noise, so it depends on when, not on how stepped."""
        return round(self._t * 1e6)

    def _pose_person(self) -> None:
        """The hand along the current segment of the timeline (before the first: where the first starts), the
        objects in view at this time."""
        lay = self.layout
        self._segment, self._phase, s = phase(lay.timeline, self._t)
        pose = lay.before
        if self._segment is not None:
            a, b = lay.legs[self._segment]
            pose = blend(a, b, s)
        self._poser.objects(self.data, lay, self._t)
        self._poser.person(self.data, lay, None if self._phase == "none" else pose, self._t)

    def phase(self) -> str:
        """The gesture phase now: none (nobody, or the arm away), rest, transport, hold or retract."""
        return self._phase

    def pointed_target(self) -> np.ndarray | None:
        """The world point the hand points at now: the current segment's target (before the first, the first's)."""
        return self.layout.aimed(self._segment)

    # --- camera --------------------------------------------------------------------------------------------
    def camera(self) -> Pinhole:
        """The eye camera as it is now (after any saccade)."""
        return camera_of(self.model, self.data, self.width, self.height)

    def ahead_px(self) -> tuple[float, float]:
        """Where the head's straight-ahead line of sight (the eyes' rest gaze, on the partner) falls in the
        current image: the image centre at rest, elsewhere after a saccade (proto's `ahead_px`).

        Why the robot says it: the head-centred angles of the contract (where the person points, where to look)
        stay put when the eyes move, and this is the one number a stage needs to measure them in any image. It
        is proprioception (joint angles and the camera's intrinsics), not scene truth.
        """
        cam, rest = self.camera(), self.rest_camera
        c = cam.centre_px
        px = cam.project(cam.pos + rest.gaze)
        if px is None or (abs(px[0] - c[0]) < 1e-6 and abs(px[1] - c[1]) < 1e-6):
            return c  # exactly the centre at rest, so a first saccade sees the very numbers it always saw
        return (float(px[0]), float(px[1]))

    def render(self) -> np.ndarray:
        """The left eye's image now: (H, W, 3) uint8 RGB, with the scenario's sensor noise."""
        me = threading.get_ident()
        if self._renderer is None:
            self.model.vis.global_.offwidth = max(self.width, int(self.model.vis.global_.offwidth))
            self.model.vis.global_.offheight = max(self.height, int(self.model.vis.global_.offheight))
            self.model.vis.quality.offsamples = self.msaa_samples
            self._renderer = mujoco.Renderer(self.model, self.height, self.width)
            self._render_thread = me
        elif self._render_thread != me:
            raise RuntimeError("Simulation.render() must stay in the thread of its first render "
                               "(MuJoCo's GL context belongs to that thread); make one Simulation per thread")
        flags = self._renderer.scene.flags
        flags[mujoco.mjtRndFlag.mjRND_SHADOW] = int(self.scenario.lighting.shadows)
        flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = 0
        flags[mujoco.mjtRndFlag.mjRND_SKYBOX] = 0
        self._renderer.update_scene(self.data, camera=self._cam_id, scene_option=self._option)
        img = self._renderer.render()
        sigma = self.scenario.camera_noise_sigma
        if sigma > 0:
            noise = np.random.default_rng([self.seed, 3, self._tick()]).normal(0.0, sigma, img.shape)
            img = np.clip(img + noise, 0, 255).astype(np.uint8)
        return img

    def close(self) -> None:
        """Free the renderer (call from the rendering thread)."""
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    def __del__(self) -> None:
        """A Simulation dropped without close(): free its GL context where that is allowed, else let it go.

        Why: an EGL context belongs to the thread it is current in; freeing it from another thread (the garbage
        collector runs wherever an allocation triggers it) is EGL_BAD_ACCESS, which MuJoCo's Renderer.__del__
        raised as an "exception ignored" traceback at the end of test runs. In its own thread the renderer is
        closed as close() would; from another, its handles are dropped unfreed (the process's exit frees them).
        """
        r = getattr(self, "_renderer", None)
        if r is None:
            return
        self._renderer = None
        if threading.get_ident() == self._render_thread:
            try:
                r.close()
            except Exception:  # a finaliser must not raise; the context goes with the process
                pass
        else:
            r._mjr_context = None  # MuJoCo's own __del__ would free them here, in the wrong thread
            r._gl_context = None

    # --- read back -----------------------------------------------------------------------------------------
    def fingertip(self) -> np.ndarray:
        """World position of the index fingertip now."""
        g = self.model.geom("point_index").id
        r, half = self.model.geom_size[g][:2]
        return self.data.geom_xpos[g] + (half + r) * self.data.geom_xmat[g].reshape(3, 3)[:, 2]

    def truth(self) -> dict[str, Any]:
        """SceneTruth's fields (no stamp): image angles around the current image centre, y up."""
        cam = self.camera()
        c = cam.centre_px
        ball_px = cam.project(self.layout.ball) or c
        phase = self._phase
        tip_px = pointed = None
        if phase != "none":  # nobody, or the pointing arm away: no hand in view
            tip = cam.project(self.fingertip())
            tip_px = (float(tip[0]), float(tip[1])) if tip else None
            aimed = self.pointed_target()
            target = cam.project(aimed) if aimed is not None else None
            if phase in ("transport", "hold", "retract") and tip and target:
                pointed = image_angle(tip, target)
        return {
            "scenario": self.scenario.name,
            "ball_angle_rad": image_angle(c, ball_px),
            "ball_px": (float(ball_px[0]), float(ball_px[1])),
            "pointed_angle_rad": pointed,
            "phase": phase,
            "fingertip_px": tip_px,
            "gaze_to_ball_deg": angle_between_deg(cam.gaze, self.layout.ball - cam.pos),
            **self.pointed(),
        }

    def labels(self) -> dict[str, Any]:
        """More ground truth for datasets than SceneTruth carries: actor, joints and target in world and pixels."""
        cam = self.camera()
        hand = self.model.body("point_hand").id
        fore = self.model.body("point_fore").id
        a = self.scenario.actor
        wrist = self.data.xpos[hand].copy()
        elbow = 2.0 * self.data.xpos[fore] - wrist  # the forearm body sits midway between elbow and wrist
        points = {"fingertip": self.fingertip(), "wrist": wrist, "elbow": elbow,
                  "knuckle": wrist + a.palm_m * self.data.xmat[hand].reshape(3, 3)[:, 0]}
        aimed = self.pointed_target()
        if aimed is not None:
            points["target"] = aimed
        out: dict[str, Any] = {"actor_id": a.actor_id, "handedness": a.handedness, "seed": self.seed,
                               "frame": self.frame, "sim_time_s": self._t}
        for name, p in points.items():
            px = cam.project(p) if self.scenario.timeline else None
            out[f"{name}_world"] = tuple(float(x) for x in p)
            out[f"{name}_px"] = (float(px[0]), float(px[1])) if px else None
        return out

    def eye_state(self) -> dict[str, Any]:
        """EyeState's fields (no stamp): joint angles, the world gaze direction, last fixation, settled."""
        q = self.data.qpos[self._qadr]
        v = self.data.qvel[self._vadr]
        cfg = self.motor.config
        settled = bool(np.all(np.abs(q - self._targets) < cfg.settle_tol_rad)
                       and np.all(np.abs(v) < cfg.settle_vel_rad_s))
        g = self.camera().gaze
        return {
            "pan_rad": float(q[1]),
            "tilt_rad": float(q[0]),
            "gaze_dir": (float(g[0]), float(g[1]), float(g[2])),
            "fixation_angle_rad": self.motor.fixation_angle_rad,
            "settled": settled,
            "ahead_px": self.ahead_px(),
        }

    # --- motor control -------------------------------------------------------------------------------------
    def command_saccade(self, angle_rad: float, objects: Sequence[SeenObject] = (),
                        target_deg: tuple[float, float] | None = None) -> SaccadeResult:
        """The paper's motor control: validate, pick the target pixel (the seen object nearest the angle within
        the tolerance, else the semicircle; `objects` in pixels of the current image), aim both eyes at it.

        The angle is head-centred (proto v3): measured around `ahead_px`, which is the image centre while the
        eyes look straight ahead, so the same command names the same place on the table after a saccade. With
        `target_deg` (a 2-D model's place, retinotopic) the eyes go to that pixel of the current image instead,
        with no snap to an object."""
        reason = self.motor.check(angle_rad, self._t, planar=target_deg is not None)
        if reason is not None:
            return self.motor.reject(angle_rad, reason)
        cam = self.camera()
        cfg = self.motor.config
        if target_deg is not None:
            aim = Aim(target_pixel(target_deg, cam.centre_px, cam.focal_px), "target")
        else:
            aim = aim_pixel(float(angle_rad), objects, self.ahead_px(), cam.ref_scale * cfg.semicircle_radius_px,
                            cfg.object_snap_tol_rad)
        px = aim.px
        ray = cam.ray(px)
        geom = np.array([-1], dtype=np.int32)
        dist = mujoco.mj_ray(self.model, self.data, cam.pos, ray, SCENE_GROUPS, 1, -1, geom)
        point = cam.pos + (dist if dist > 0 else 5.0) * ray
        pan, tilt = fixation_angles(self.data.xmat[self._head_id].reshape(3, 3), cam.pos, point)
        result = self.motor.accept(angle_rad, self._t, px, pan, tilt, aim.aimed_at)
        self._targets = np.array([result.tilt_rad, result.pan_rad, result.pan_rad])
        self.data.ctrl[:] = self._targets
        return result

    def objects(self) -> list[dict[str, Any]]:
        """Truth per object on the table, beyond SceneTruth's one ball: name, pixel, image angle around the
        current centre, the gaze's angle to it, and whether the hand points at it now (`pointed`)."""
        cam = self.camera()
        aimed = self.pointed_target()
        pointing = self._phase in ("transport", "hold")
        out = []
        for name, p in self.layout.balls:
            px = cam.project(p) or cam.centre_px
            out.append({"name": name, "px": (float(px[0]), float(px[1])), "angle_rad": image_angle(cam.centre_px, px),
                        "gaze_deg": angle_between_deg(cam.gaze, p - cam.pos),
                        "pointed": bool(pointing and aimed is not None and np.allclose(aimed, p))})
        return out

    def in_view(self) -> list[dict[str, Any]]:
        """Every object of the scene that the camera sees now, with its pixel and its radius in pixels: the balls,
        the cueing task's fixation mark and the clutter, whichever are placed and project into the frame.

        Why: the truth a detector's output is judged by (docs/results/perception.md counts what perception
        reports that is none of these); an object hidden behind the hand still counts as in view."""
        cam = self.camera()
        out = []
        for body, geom in (("ball", "ball"), ("ball2", "ball2"), ("fixmark", "fixmark"),
                           *((f"clutter{i}", f"clutter{i}") for i in range(3))):
            pos = self.data.xpos[self.model.body(body).id]
            if pos[2] < -1.0:  # parked out of the scene (poser.HIDDEN)
                continue
            px = cam.project(pos)
            if px is None or not (0 <= px[0] < self.width and 0 <= px[1] < self.height):
                continue
            depth = float(np.dot(pos - cam.pos, cam.gaze))
            size = float(np.max(self.model.geom_size[self.model.geom(geom).id]))
            out.append({"name": body, "px": (float(px[0]), float(px[1])),
                        "radius_px": cam.focal_px * size / max(depth, 1e-6)})
        return out

    def pointed(self) -> dict[str, Any]:
        """SceneTruth's two-object fields: the name of the object pointed at now (None: none) and the gaze's
        angle to it, `gaze_to_pointed_deg`."""
        hit = next((o for o in self.objects() if o["pointed"]), None)
        return {"pointed_object": hit["name"] if hit else None, "gaze_to_pointed_deg": hit["gaze_deg"] if hit else None}
