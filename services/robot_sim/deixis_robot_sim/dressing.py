"""The compiled MuJoCo scene dressed for one scenario: the actor's body and colours, the light, the wall.

Why a layer of its own: the MJCF (assets/scene.xml) fixes only the topology (room, table, ball, clutter, robot
head with eyes, a person as mocap segments). An actor's arm lengths, the skin and sleeve colours, the light, the
wall texture and the ball's size are edits of the compiled model, so one compiled file serves every randomised
scenario. The eye camera is read back here too: placement (layout.py) is written in its rest view.
"""

from __future__ import annotations

import colorsys
import math
from importlib import resources

import mujoco
import numpy as np

from .camera import Pinhole
from .parts import SceneObject
from .scenario import Scenario

TABLE_Z = 0.75
BENT_RAD = math.radians(15.0)  # how far a `bent` index finger curls down from the back of the hand
CAMERA = "left_eye"
EYE_JOINTS = ("eyes_tilt", "left_eye_pan", "right_eye_pan")
WALL_MATERIALS = {"plain": "mat_plain", "checker": "mat_checker", "gradient": "mat_gradient", "noise": "mat_noise"}
BALL_BODIES = ("ball", "ball2")  # the scene's balls in the order of the scenario's ball objects
MARK_BODY = "fixmark"
UNUSED_RGB = (0.15, 0.7, 0.2)  # a ball body no object uses (hidden)
SCENE_GROUPS = np.array([1, 1, 0, 0, 0, 0], dtype=np.uint8)  # rays see the room and objects, not people


def load_model() -> mujoco.MjModel:
    """Compile the packaged scene (a fresh model: scenarios edit it)."""
    path = resources.files("deixis_robot_sim").joinpath("assets/scene.xml")
    with resources.as_file(path) as p:
        return mujoco.MjModel.from_xml_path(str(p))


def rest_camera(model: mujoco.MjModel, data: mujoco.MjData, width: int, height: int) -> Pinhole:
    """The eye camera with the eyes at zero: the frame in which scenarios are written."""
    saved = data.qpos.copy()
    data.qpos[:] = 0.0
    mujoco.mj_kinematics(model, data)
    mujoco.mj_camlight(model, data)
    cam = camera_of(model, data, width, height)
    data.qpos[:] = saved
    mujoco.mj_kinematics(model, data)
    mujoco.mj_camlight(model, data)
    return cam


def camera_of(model: mujoco.MjModel, data: mujoco.MjData, width: int, height: int) -> Pinhole:
    cid = model.camera(CAMERA).id
    return Pinhole(data.cam_xpos[cid].copy(), data.cam_xmat[cid].reshape(3, 3).copy(), width, height,
                   float(model.cam_fovy[cid]))


def _resize(model: mujoco.MjModel, name: str, size: tuple[float, ...], pos: tuple[float, float, float]) -> None:
    g = model.geom(name).id
    s = np.zeros(3)
    s[: len(size)] = size
    model.geom_size[g] = s
    model.geom_pos[g] = pos
    kind = model.geom_type[g]
    if kind == mujoco.mjtGeom.mjGEOM_SPHERE:
        half = np.array([s[0]] * 3)
    elif kind == mujoco.mjtGeom.mjGEOM_CAPSULE:
        half = np.array([s[0], s[0], s[1] + s[0]])
    elif kind == mujoco.mjtGeom.mjGEOM_CYLINDER:
        half = np.array([s[0], s[0], s[1]])
    else:
        half = s.copy()
    model.geom_rbound[g] = float(np.linalg.norm(half))
    model.geom_aabb[g] = np.concatenate([np.zeros(3), half])


def dress(model: mujoco.MjModel, scn: Scenario, rng: np.random.Generator) -> None:
    """Apply the actor's body and colours, the light and the background to the compiled model."""
    a, th = scn.actor, scn.actor.thickness
    hs = 1.0 if a.handedness == "right" else -1.0
    for arm in ("point", "idle"):
        _resize(model, f"{arm}_upper", (0.042 * th, a.upper_arm_m / 2), (0, 0, 0))
        _resize(model, f"{arm}_fore", (0.032 * th, a.forearm_m / 2), (0, 0, 0))
    r = 0.0095 * th
    _resize(model, "point_palm", (a.palm_m / 2, 0.04 * th, 0.018 * th), (a.palm_m / 2, -hs * 0.03 * th, 0))
    bend = BENT_RAD if scn.hand_shape == "bent" else 0.0  # the index tip curls 15 degrees down
    half = (a.finger_m - r) / 2
    if scn.hand_shape == "fist":  # the index curled in with the others: a knuckle's stub, no finger
        _resize(model, "point_index", (r, 0.006), (a.palm_m + 0.004, 0, -0.008 * th))
    else:
        _resize(model, "point_index", (r, half), (a.palm_m + half * math.cos(bend), 0, -half * math.sin(bend)))
    qi = np.zeros(4)
    mujoco.mju_euler2Quat(qi, np.array([0.0, math.pi / 2 + bend, 0.0]), "xyz")
    model.geom_quat[model.geom("point_index").id] = qi
    fist = model.geom("point_fist").id
    if scn.hand_shape == "whole":  # the other fingers extended beside the index: a whole-hand point
        _resize(model, "point_fist", (0.014 * th, 0.3 * a.finger_m), (a.palm_m + 0.3 * a.finger_m, -hs * 0.028 * th, 0))
        model.geom_quat[fist] = qi
    else:
        _resize(model, "point_fist", (0.017 * th, 0.024 * th), (a.palm_m + 0.008, -hs * 0.032 * th, -0.01 * th))
        model.geom_quat[fist] = (math.cos(math.pi / 4), math.sin(math.pi / 4), 0.0, 0.0)
    _resize(model, "point_thumb", (0.0105 * th, 0.016), (0.72 * a.palm_m, hs * 0.004 * th, -0.02 * th))
    q = np.zeros(4)
    mujoco.mju_euler2Quat(q, np.array([0.0, math.pi / 2, 0.0]), "xyz")
    qz = np.array([math.cos(-hs * 0.25), 0, 0, math.sin(-hs * 0.25)])  # tucked under the index knuckle
    mujoco.mju_mulQuat(model.geom_quat[model.geom("point_thumb").id], qz, q)
    _resize(model, "idle_palm", (a.palm_m / 2 + 0.02, 0.042 * th, 0.02 * th), (a.palm_m / 2 + 0.02, 0, 0))
    balls = [o for o in scn.objects if o.kind == "ball"]
    for body, o in zip(BALL_BODIES, balls + [SceneObject("unused", rgb=UNUSED_RGB)] * len(BALL_BODIES), strict=False):
        _resize(model, body, (o.size_m,), (0, 0, 0))
        model.geom_rgba[model.geom(body).id] = (*o.colour, 1)
    for o in scn.objects:
        if o.kind == "mark":  # a small floating mark: the cueing task's fixation mark (cue.py)
            _resize(model, MARK_BODY, (o.size_m,), (0, 0, 0))
            model.geom_rgba[model.geom(MARK_BODY).id] = (*o.colour, 1)

    mat = {n: model.material(n).id for n in ("mat_skin", "mat_sleeve", "mat_shirt", "mat_table")}
    model.mat_rgba[mat["mat_skin"]] = (*a.skin_rgb, 1)
    model.mat_rgba[mat["mat_sleeve"]] = (*a.sleeve_rgb, 1)
    model.mat_rgba[mat["mat_shirt"]] = (*a.shirt_rgb, 1)
    model.mat_rgba[mat["mat_table"]] = (*scn.background.table_rgb, 1)
    forearm_mat = mat["mat_skin"] if a.sleeve == "short" else mat["mat_sleeve"]
    for g in ("point_fore", "idle_fore"):
        model.geom_matid[model.geom(g).id] = forearm_mat

    wall = model.material(WALL_MATERIALS[scn.background.family]).id
    model.geom_matid[model.geom("wall").id] = wall
    tint = np.array(scn.background.wall_rgb)
    if scn.background.family != "plain":
        tint = tint / max(float(tint.max()), 1e-3)
    model.mat_rgba[wall] = (*tint, 1)

    lt = scn.lighting
    frm = np.array([math.cos(lt.elevation_rad) * math.cos(lt.azimuth_rad),
                    math.cos(lt.elevation_rad) * math.sin(lt.azimuth_rad), math.sin(lt.elevation_rad)])
    model.light_dir[0] = -frm
    model.light_pos[0] = np.array([0.5, 0.0, TABLE_Z]) + 2.0 * frm
    model.light_diffuse[0] = 0.7 * lt.intensity
    model.vis.headlight.ambient[:] = lt.ambient
    for i in range(3):
        h = (rng.uniform(0.0, 0.5) + 0.75 * (i == 2)) % 1.0  # warm and green-pink hues: never the ball's blue
        model.geom_rgba[model.geom(f"clutter{i}").id] = (*colorsys.hsv_to_rgb(h, 0.7, 0.85), 1)
