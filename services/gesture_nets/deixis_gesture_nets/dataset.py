"""The training set: randomised pointing gestures rendered by robot_sim, read by the features core.

Why it is built this way: one feature code path. Every frame goes through `deixis_features.edge_features` and
a `FlowTracker`, the very functions the features service runs live, at the live camera's frame rate (the flow
search radius is in pixels per frame, so a dataset at another rate would teach another motion scale). Actors,
angles and backgrounds come from `deixis_robot_sim.randomize`, which places the hand first and the target where
the finger points, so labels are uniform and the hand stays in the fovea. Each clip renders its rest frames
before onset, the whole transport and the first `hold_frames` of the hold (a still hand repeats itself, so
more hold frames cost time and add little); `rest` and `none` clips (the hand at rest, nobody) are the
negatives that teach silence. Every random draw comes from the dataset seed.
"""

from __future__ import annotations

import math
import os
from concurrent.futures import ProcessPoolExecutor
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np
from tqdm import tqdm

from .frames import PHASE_CODE, Frames

MAX_REDRAWS = 20
FAMILIES = ("plain", "checker", "gradient", "noise")  # robot_sim's background families, id = index


@dataclass(frozen=True)
class DatasetConfig:
    """How many actors and gestures, at what frame rate and size; `families` the backgrounds drawn from."""

    actors: int = field(default=12, metadata={"help": "distinct actors"})
    gestures_per_actor: int = field(default=16, metadata={"help": "pointing clips per actor"})
    negatives_per_actor: int = field(default=2, metadata={"help": "rest and no-person clips per actor"})
    fps: float = field(default=30.0, metadata={"help": "camera frame rate (the live camera's)"})
    max_frames: int = field(default=45, metadata={"help": "frames per clip at most"})
    rest_frames: int = field(default=3, metadata={"help": "rest frames kept before onset at most"})
    hold_frames: int = field(default=6, metadata={"help": "hold frames kept per clip"})
    negative_frames: int = field(default=12, metadata={"help": "frames of a negative clip"})
    width: int = 320
    height: int = 240
    families: tuple[str, ...] = FAMILIES
    workers: int = field(default=1, metadata={"help": "rendering processes"})
    seed: int = 0

    def __post_init__(self) -> None:
        if self.actors < 1 or self.gestures_per_actor < 0 or self.negatives_per_actor < 0:
            raise ValueError("actors >= 1, gestures_per_actor >= 0 and negatives_per_actor >= 0 are required")
        if not (math.isfinite(self.fps) and self.fps > 0) or self.max_frames < 2 or self.workers < 1:
            raise ValueError("fps > 0, max_frames >= 2 and workers >= 1 are required")
        unknown = set(self.families) - set(FAMILIES)
        if unknown or not self.families:
            raise ValueError(f"families must be drawn from {FAMILIES}, got {self.families}")


@dataclass(frozen=True)
class Clip:
    """One clip to render: which actor, which gesture id, which kind and family, and its own seed."""

    actor: int
    gesture: int
    kind: str
    family: str
    seed: int


def plan_clips(cfg: DatasetConfig) -> list[Clip]:
    """Every clip of the dataset; an actor's clips are drawn from its own stream, so actors are independent."""
    clips = []
    gid = 0
    for a in range(cfg.actors):
        rng = np.random.default_rng([cfg.seed, a])
        kinds = ["point"] * cfg.gestures_per_actor + [("rest", "none")[i % 2] for i in range(cfg.negatives_per_actor)]
        for kind in kinds:
            family = cfg.families[int(rng.integers(len(cfg.families)))]
            clips.append(Clip(a, gid, kind, family, int(rng.integers(0, 2**31 - 1))))
            gid += 1
    return clips


def _window(scn: Any, cfg: DatasetConfig) -> tuple[float, int]:
    """Start time and frame count of a clip: rest before onset, the transport, the first hold frames."""
    dt = 1.0 / cfg.fps
    if scn.gesture != "point":
        return 0.0, min(cfg.max_frames, cfg.negative_frames)
    start = max(0.0, scn.onset_s - cfg.rest_frames * dt)
    end = scn.onset_s + scn.transport_s + cfg.hold_frames * dt
    return start, min(cfg.max_frames, math.ceil((end - start) / dt))


def render_clip(clip: Clip, cfg: DatasetConfig) -> Frames:
    """Render one clip and compute its features with the features core; labels from the scene's truth."""
    from deixis_features.edges import edge_features
    from deixis_features.flow import FlowTracker
    from deixis_features.params import FeatureParams
    from deixis_robot_sim.randomize import sample_actor, sample_gesture
    from deixis_robot_sim.simulation import Simulation

    actor = sample_actor(np.random.default_rng([cfg.seed, clip.actor, 0]), f"actor{clip.actor}")
    rng = np.random.default_rng(clip.seed)
    for _ in range(MAX_REDRAWS):
        scn = sample_gesture(rng, actor, clip.family, kind=clip.kind)
        sim = Simulation(scn, width=cfg.width, height=cfg.height)
        # A finger line tipped toward the camera at a shallow angle meets the table behind the camera: the
        # target has no image, so the scene's truth has no pointed angle. Such a draw is replaced.
        if scn.gesture != "point" or sim.rest_camera.project(sim.layout.target) is not None:
            break
    else:
        raise RuntimeError(f"clip {clip}: no drawable target in {MAX_REDRAWS} draws")
    params = FeatureParams()
    tracker = FlowTracker(params)
    start, count = _window(scn, cfg)
    dt = 1.0 / cfg.fps
    if start > 0:
        sim.advance(start)
    rows: dict[str, list[Any]] = {k: [] for k in ("edges", "flow", "valid", "angle", "phase", "tip", "t_frac")}
    try:
        for i in range(count):
            if i:
                sim.advance(dt)
            rgb = sim.render()
            truth = sim.truth()
            flow = tracker.update(rgb, i)
            rows["edges"].append(edge_features(rgb, params))
            rows["flow"].append(flow if flow is not None else np.zeros(392, np.float32))
            rows["valid"].append(flow is not None)
            angle = truth["pointed_angle_rad"]
            rows["angle"].append(np.nan if angle is None else angle)
            rows["phase"].append(PHASE_CODE[truth["phase"]])
            tip = truth["fingertip_px"]
            rows["tip"].append((np.nan, np.nan) if tip is None else tip)
            rows["t_frac"].append(_t_frac(scn, sim.sim_time_s, truth["phase"]))
    finally:
        sim.close()
    tip = np.asarray(rows["tip"], dtype=np.float32)
    motion = np.full(count, np.nan, dtype=np.float32)
    motion[1:] = np.hypot(*(tip[1:] - tip[:-1]).T)
    return Frames(
        edges=np.asarray(rows["edges"], dtype=np.float32), flow=np.asarray(rows["flow"], dtype=np.float32),
        flow_valid=np.asarray(rows["valid"], dtype=bool), angle_rad=np.asarray(rows["angle"], dtype=np.float32),
        phase=np.asarray(rows["phase"], dtype=np.int8), fingertip_px=tip, motion_px=motion,
        actor=np.full(count, clip.actor, dtype=np.int32), gesture=np.full(count, clip.gesture, dtype=np.int32),
        family=np.full(count, FAMILIES.index(clip.family), dtype=np.int8),
        t_frac=np.asarray(rows["t_frac"], dtype=np.float32),
    )


def _t_frac(scn: Any, t: float, phase: str) -> float:
    """How far into its phase a frame is, 0..1 (transport: 0 = the hand starts to lift)."""
    if phase == "transport":
        return float(np.clip((t - scn.onset_s) / scn.transport_s, 0.0, 1.0))
    if phase == "hold" and scn.hold_s:
        return float(np.clip((t - scn.onset_s - scn.transport_s) / scn.hold_s, 0.0, 1.0))
    return 0.0


def _render_star(args: tuple[Clip, DatasetConfig]) -> Frames:
    return render_clip(*args)


def make_dataset(cfg: DatasetConfig, progress: bool = True) -> tuple[Frames, dict[str, Any]]:
    """Render every clip (in `cfg.workers` processes) and return the frames and the config that made them."""
    os.environ.setdefault("MUJOCO_GL", "egl")
    clips = plan_clips(cfg)
    jobs = [(c, cfg) for c in clips]
    bar = tqdm(total=len(clips), desc="clips", unit="clip", disable=not progress)
    parts: list[Frames] = []
    if cfg.workers == 1:
        for job in jobs:
            parts.append(_render_star(job))
            bar.update()
    else:
        with ProcessPoolExecutor(cfg.workers) as pool:
            for part in pool.map(_render_star, jobs, chunksize=4):
                parts.append(part)
                bar.update()
    bar.close()
    frames = Frames.concat(parts)
    meta = {"config": asdict(cfg), "clips": len(clips), "frames": len(frames), "families": list(FAMILIES),
            "feature_params": _feature_params()}
    return frames, meta


def _feature_params() -> dict[str, Any]:
    from deixis_features.params import FeatureParams

    return asdict(FeatureParams())
