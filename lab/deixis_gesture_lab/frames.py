"""A labelled set of feature frames: what the dataset writes, training reads and evaluation splits.

Why one container: every split must be by actor and gesture, never by frame, so the labels (actor, gesture,
phase, family, the truth angle and fingertip) travel row by row with the features, and every selection keeps
them together. Stored as one compressed .npz beside a JSON file with the config that made it.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

import numpy as np

from deixis_proto import (
    EDGE_FEATURES,
    EDGE_ORIENTATIONS_DEG,
    FEATURE_GRID,
    FLOW_DIRECTIONS,
    FLOW_FEATURES,
    GESTURE_PHASES,
)

PHASES = GESTURE_PHASES  # the contract's gesture phases (proto), in its order
PHASE_CODE = {p: i for i, p in enumerate(PHASES)}
# Where the eyes look: ahead (their rest pose, the hand near the fovea's centre), turned by a saccade to a point
# on the motor semicircle (the hand off the centre), or fixating the ball (the ball in the fovea's centre).
VIEWS = ("ahead", "saccade", "ball")
VIEW_CODE = {v: i for i, v in enumerate(VIEWS)}


@dataclass
class Frames:
    """Row-aligned arrays, one row per rendered frame.

    edges (N,196) and flow (N,392) float32; flow_valid (N,) False on a gesture's first frame; angle_rad (N,)
    the truth image-plane pointed angle (NaN where nobody points); phase (N,) codes into PHASES; fingertip_px
    (N,2) (NaN without a hand); motion_px (N,) fingertip displacement since the previous frame; actor, gesture
    (N,) ids; family (N,) the lighting/background family id; t_frac (N,) the frame's fraction of its phase;
    view (N,) codes into VIEWS (where the eyes look; a frame with the eyes turned away is a negative).
    """

    edges: np.ndarray
    flow: np.ndarray
    flow_valid: np.ndarray
    angle_rad: np.ndarray
    phase: np.ndarray
    fingertip_px: np.ndarray
    motion_px: np.ndarray
    actor: np.ndarray
    gesture: np.ndarray
    family: np.ndarray
    t_frac: np.ndarray
    view: np.ndarray

    def __post_init__(self) -> None:
        n = len(self.edges)
        for f in fields(self):
            value = getattr(self, f.name)
            if len(value) != n:
                raise ValueError(f"Frames.{f.name} has {len(value)} rows, edges has {n}")
        if self.edges.ndim != 2 or self.edges.shape[1] != EDGE_FEATURES:
            raise ValueError(f"edges must be (N, {EDGE_FEATURES}), got {self.edges.shape}")
        if self.flow.ndim != 2 or self.flow.shape[1] != FLOW_FEATURES:
            raise ValueError(f"flow must be (N, {FLOW_FEATURES}), got {self.flow.shape}")

    def __len__(self) -> int:
        return len(self.edges)

    def select(self, mask: np.ndarray) -> Frames:
        """The rows where `mask` (bool (N,) or an index array) holds, every label kept with its row."""
        return Frames(**{f.name: getattr(self, f.name)[mask] for f in fields(self)})

    def is_phase(self, *names: str) -> np.ndarray:
        return np.isin(self.phase, [PHASE_CODE[n] for n in names])

    @property
    def pointing(self) -> np.ndarray:
        """Rows whose truth has a pointed angle and a pointing phase (transport or hold), the eyes ahead."""
        return self.is_phase("transport", "hold") & np.isfinite(self.angle_rad) & (self.view == 0)

    @property
    def still(self) -> np.ndarray:
        """Rows where nobody points and no gesture is on its way: no person, or a hand at rest in a clip that never
        points, and every frame with the eyes turned away (after a saccade, the ball fixated), whatever the person
        does. The rest frames before a reach (`poised`) are not among them: they are a choice of the training
        (`TrainConfig.edge_silent_poised`)."""
        return self.is_phase("none") | self._rest_clip() | (self.view != 0)

    @property
    def poised(self) -> np.ndarray:
        """Rest frames of clips that point, the eyes ahead: robot_sim's natural reach starts (and a retract ends)
        with the hand raised, retracted 45-90 px back along the pointing line, ready to point but not pointing."""
        return self.is_phase("rest") & (self.view == 0) & np.isin(self.gesture, self._pointing_clips())

    def _pointing_clips(self) -> np.ndarray:
        return np.unique(self.gesture[self.is_phase("transport", "hold", "retract") & (self.view == 0)])

    def _rest_clip(self) -> np.ndarray:
        return self.is_phase("rest") & (self.view == 0) & ~np.isin(self.gesture, self._pointing_clips())

    def negative_kinds(self) -> dict[str, np.ndarray]:
        """The kinds of frame on which nobody points, each a row mask: the issue's false-gesture sets.

        nobody: no person, eyes ahead; rest: the hand lying at rest in a clip that never points, eyes ahead;
        poised: the raised hand before a reach (or after its retract), eyes ahead; saccade: the eyes turned to a
        point on the motor semicircle (the person points and holds, rests or is absent); ball: the eyes
        fixating the ball (nobody, or the hand at rest)."""
        return {"nobody": self.is_phase("none") & (self.view == 0), "rest": self._rest_clip(), "poised": self.poised,
                "saccade": self.view == VIEW_CODE["saccade"], "ball": self.view == VIEW_CODE["ball"]}

    @staticmethod
    def concat(parts: list[Frames]) -> Frames:
        if not parts:
            raise ValueError("Frames.concat needs at least one part")
        return Frames(**{f.name: np.concatenate([getattr(p, f.name) for p in parts]) for f in fields(Frames)})

    def mirrored(self, width_px: int = 320) -> Frames:
        """The same frames seen in a mirror (x -> -x): a left-handed actor in a mirrored room, same labels' logic.

        Feature layouts are deixis_features': edges (r*7 + c)*4 + o with o in 0, 45, 90, 135 deg (y up), flow
        (r*7 + c)*8 + k with direction k*45 deg. A mirror swaps columns c <-> 6 - c, orientations 45 <-> 135,
        flow directions k -> 4 - k (mod 8), and angles theta -> pi - theta. The fovea is centred, so a column of
        receptive fields maps onto a column. Gesture and actor ids are kept: a mirrored copy of a gesture must
        land on the same side of every split as the gesture.
        """
        n = len(self)
        g, o, d = FEATURE_GRID, len(EDGE_ORIENTATIONS_DEG), FLOW_DIRECTIONS
        edges = self.edges.reshape(n, g, g, o)[:, :, ::-1, :][..., [0, 3, 2, 1]].reshape(n, EDGE_FEATURES)
        flow = self.flow.reshape(n, g, g, d)[:, :, ::-1, :][..., [(d // 2 - k) % d for k in range(d)]].reshape(
            n, FLOW_FEATURES)
        angle = np.arctan2(np.sin(np.pi - self.angle_rad), np.cos(np.pi - self.angle_rad)).astype(np.float32)
        tip = self.fingertip_px.copy()
        tip[:, 0] = (width_px - 1) - tip[:, 0]
        kept = {f.name: getattr(self, f.name) for f in fields(self)}
        return Frames(**{**kept, "edges": np.ascontiguousarray(edges), "flow": np.ascontiguousarray(flow),
                         "angle_rad": angle, "fingertip_px": tip})

    def save(self, path: Path, config: dict[str, Any]) -> None:
        """`<path>.npz` with the arrays and `<path>.json` with the config that made them."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        np.savez_compressed(path.with_suffix(".npz"), **{f.name: getattr(self, f.name) for f in fields(self)})
        path.with_suffix(".json").write_text(json.dumps(config, indent=2, sort_keys=True) + "\n")

    @staticmethod
    def load(path: Path) -> tuple[Frames, dict[str, Any]]:
        path = Path(path)
        npz = path.with_suffix(".npz")
        if not npz.is_file():
            raise FileNotFoundError(f"no dataset at {npz}: run `deixis gestures make-dataset` first")
        with np.load(npz) as data:
            arrays = {f.name: data[f.name] for f in fields(Frames) if f.name in data.files}
        if "view" not in arrays and "edges" in arrays:  # a dataset from before the eyes turned: all ahead
            arrays["view"] = np.zeros(len(arrays["edges"]), dtype=np.int8)
        missing = {f.name for f in fields(Frames)} - set(arrays)
        if missing:
            raise ValueError(f"dataset {npz} lacks arrays {sorted(missing)}")
        frames = Frames(**arrays)
        meta_path = path.with_suffix(".json")
        config = json.loads(meta_path.read_text()) if meta_path.is_file() else {}
        return frames, config
