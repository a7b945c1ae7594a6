"""The training set: randomised pointing gestures rendered by robot_sim, read by the features core.

Why it is built this way: one feature code path. Every frame goes through `deixis_features.edge_features` and
a `FlowTracker`, the very functions the features service runs live, at the live camera's frame rate (the flow
search radius is in pixels per frame, so a dataset at another rate would teach another motion scale). Actors,
angles and backgrounds come from `deixis_gesture_lab.randomize`, which places the hand first and the target where
the finger points, so labels are uniform and the hand stays in the fovea. `rest` and `none` clips (the hand at rest,
nobody) are the negatives that teach silence, and so are the eye-turned clips of `negatives` (after a saccade,
the ball fixated), the frames the closed loop sees once the robot has looked away from the hand. Every random
draw comes from the dataset seed.

Which frames: a clip's frames are near duplicates of each other, so what the networks learn from is the number
of distinct gestures, not frames. Each clip keeps a few frames (a rest frame, transport frames spread over the
reach, two early hold frames), and each kept frame is rendered after the frame before it, so it has real flow.
That renders ~16 frames a clip instead of ~40 and buys 2.5 times the gestures for the same time.
"""

from __future__ import annotations

import itertools
import math
from concurrent.futures import ProcessPoolExecutor
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np
from tqdm import tqdm

from .frames import Frames
from .negatives import EYE_KINDS, plan_eye_clip, render_eye_clip
from .recorder import Recorder

MAX_REDRAWS = 20
FAMILIES = ("plain", "checker", "gradient", "noise")  # robot_sim's background families, id = index


@dataclass(frozen=True)
class DatasetConfig:
    """How many actors and clips, which frames of each clip, at what frame rate and size.

    `family_weights` are the draw probabilities of `families` (the last, the evaluation's held-out family,
    is drawn less often so that holding it out costs little training data).
    """

    actors: int = field(default=12, metadata={"help": "distinct actors"})
    first_actor: int = field(default=0, metadata={"help": "id of the first actor (extend a dataset in parts)"})
    gestures_per_actor: int = field(default=22, metadata={"help": "pointing clips per actor"})
    negatives_per_actor: int = field(default=2, metadata={"help": "rest and no-person clips per actor"})
    eye_negatives_per_actor: int = field(default=2, metadata={
        "help": "clips per actor with the eyes turned away: after a saccade, the ball fixated (alternating)"})
    fps: float = field(default=30.0, metadata={"help": "camera frame rate (the live camera's)"})
    transport_frames: int = field(default=5, metadata={"help": "transport frames kept per clip"})
    hold_frames: int = field(default=2, metadata={"help": "hold frames kept per clip"})
    rest_frames: int = field(default=1, metadata={"help": "rest frames kept before onset"})
    negative_frames: int = field(default=4, metadata={"help": "frames kept per negative clip"})
    width: int = 320
    height: int = 240
    families: tuple[str, ...] = FAMILIES
    family_weights: tuple[float, ...] = (0.3, 0.3, 0.3, 0.1)
    workers: int = field(default=1, metadata={"help": "rendering processes"})
    spread: float = field(default=1.0, metadata={
        "help": "domain randomisation: actors' and scenes' ranges this many times as wide (randomize.py)"})
    seed: int = 0

    def __post_init__(self) -> None:
        if (self.actors < 1 or self.first_actor < 0 or self.gestures_per_actor < 0 or self.negatives_per_actor < 0
                or self.eye_negatives_per_actor < 0):
            raise ValueError("actors >= 1 and gestures_per_actor, negatives_per_actor, eye_negatives_per_actor >= 0 "
                             "are required")
        if not (math.isfinite(self.fps) and self.fps > 0) or self.workers < 1 or not self.spread >= 1.0:
            raise ValueError("fps > 0, workers >= 1 and spread >= 1 are required")
        if min(self.transport_frames, self.hold_frames, self.rest_frames, self.negative_frames) < 0:
            raise ValueError("frame counts must be >= 0")
        unknown = set(self.families) - set(FAMILIES)
        if unknown or not self.families:
            raise ValueError(f"families must be drawn from {FAMILIES}, got {self.families}")
        w = self.family_weights
        if len(w) != len(self.families) or min(w) < 0 or not math.isclose(sum(w), 1.0, abs_tol=1e-6):
            raise ValueError("family_weights must give one probability >= 0 per family, summing to 1")


@dataclass(frozen=True)
class Clip:
    """One clip to render: which actor, which gesture id, which kind and family, and its own seed."""

    actor: int
    gesture: int
    kind: str
    family: str
    seed: int


def plan_clips(cfg: DatasetConfig) -> list[Clip]:
    """Every clip of the dataset; an actor's clips are drawn from its own stream, so actors are independent.

    Gesture ids are actor * clips-per-actor + index, so actors 40..79 made with `first_actor=40` are exactly
    the clips an 80-actor dataset would hold for them: a dataset can be built in parts and concatenated.
    """
    clips = []
    per_actor = cfg.gestures_per_actor + cfg.negatives_per_actor + cfg.eye_negatives_per_actor
    for a in range(cfg.first_actor, cfg.first_actor + cfg.actors):
        gid = a * per_actor
        rng = np.random.default_rng([cfg.seed, a])
        kinds = (["point"] * cfg.gestures_per_actor + [("rest", "none")[i % 2] for i in range(cfg.negatives_per_actor)]
                 + [EYE_KINDS[i % 2] for i in range(cfg.eye_negatives_per_actor)])
        for kind in kinds:
            family = cfg.families[int(rng.choice(len(cfg.families), p=cfg.family_weights))]
            clips.append(Clip(a, gid, kind, family, int(rng.integers(0, 2**31 - 1))))
            gid += 1
    return clips


def kept_frames(scn: Any, cfg: DatasetConfig, rng: np.random.Generator) -> list[int]:
    """Frame indices (t = n / fps) kept from a clip: rest before onset, spread transport frames, early hold.

    Transport frames are drawn one per equal slice of the transport (stratified), so every stage of the reach
    appears; the hold frames are consecutive from a random point of its first 0.3 s.
    """
    dt = 1.0 / cfg.fps
    last = max(1, int(scn.duration_s / dt) - 1)
    if scn.gesture != "point":
        picks = rng.choice(np.arange(1, last + 1), size=min(cfg.negative_frames, last), replace=False)
        return sorted(int(n) for n in picks)
    on, end = scn.onset_s / dt, (scn.onset_s + scn.transport_s) / dt
    out = [int(on) - 1 - i for i in range(cfg.rest_frames) if int(on) - 1 - i >= 1]
    edges = np.linspace(on, end, cfg.transport_frames + 1)
    out += [int(np.ceil(rng.uniform(lo, hi))) for lo, hi in itertools.pairwise(edges)]
    h0 = int(np.ceil(end)) + int(rng.integers(0, max(1, int(0.3 / dt) - cfg.hold_frames)))
    out += [h0 + i for i in range(cfg.hold_frames)]
    return sorted({n for n in out if 1 <= n <= last})


def render_clip(clip: Clip, cfg: DatasetConfig) -> Frames:
    """Render the kept frames of a clip, each after its previous frame so that its flow is real.

    Features come from the features core (the live service's functions, through `Recorder`); labels from the
    scene's truth. Eye-turned clips (`saccade`, `ball`) are rendered by `negatives.render_eye_clip`.
    """
    from deixis_gesture_lab.randomize import sample_actor, sample_gesture
    from deixis_robot_sim.simulation import Simulation

    actor = sample_actor(np.random.default_rng([cfg.seed, clip.actor, 0]), f"actor{clip.actor}", cfg.spread)
    rng = np.random.default_rng(clip.seed)
    family = FAMILIES.index(clip.family)
    if clip.kind in EYE_KINDS:
        return render_eye_clip(plan_eye_clip(rng, actor, clip.family, clip.kind, cfg.spread), clip, cfg, rng, family)
    for _ in range(MAX_REDRAWS):
        scn = sample_gesture(rng, actor, clip.family, kind=clip.kind, spread=cfg.spread)
        sim = Simulation(scn, width=cfg.width, height=cfg.height)
        # A finger line tipped toward the camera at a shallow angle meets the table behind the camera: the
        # target has no image, so the scene's truth has no pointed angle. Such a draw is replaced.
        target = sim.layout.target
        if scn.gesture != "point" or (target is not None and sim.rest_camera.project(target) is not None):
            break
        sim.close()
    else:
        raise RuntimeError(f"clip {clip}: no drawable target in {MAX_REDRAWS} draws")
    keep = kept_frames(scn, cfg, rng)
    renders = sorted(set(keep) | {n - 1 for n in keep})
    rec = Recorder()
    dt = 1.0 / cfg.fps
    now = 0
    try:
        for n in renders:
            if n > now:
                sim.advance((n - now) * dt)
                now = n
            rec.see(sim, n, keep=n in keep, t_frac=_t_frac(scn, n * dt, sim.truth()["phase"]))
    finally:
        sim.close()
    return rec.frames(clip.actor, clip.gesture, family)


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
