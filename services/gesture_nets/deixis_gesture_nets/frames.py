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

PHASES = ("none", "rest", "transport", "hold", "retract")
PHASE_CODE = {p: i for i, p in enumerate(PHASES)}


@dataclass
class Frames:
    """Row-aligned arrays, one row per rendered frame.

    edges (N,196) and flow (N,392) float32; flow_valid (N,) False on a gesture's first frame; angle_rad (N,)
    the truth image-plane pointed angle (NaN where nobody points); phase (N,) codes into PHASES; fingertip_px
    (N,2) (NaN without a hand); motion_px (N,) fingertip displacement since the previous frame; actor, gesture
    (N,) ids; family (N,) the lighting/background family id; t_frac (N,) the frame's fraction of its phase.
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

    def __post_init__(self) -> None:
        n = len(self.edges)
        for f in fields(self):
            value = getattr(self, f.name)
            if len(value) != n:
                raise ValueError(f"Frames.{f.name} has {len(value)} rows, edges has {n}")
        if self.edges.ndim != 2 or self.edges.shape[1] != 196:
            raise ValueError(f"edges must be (N, 196), got {self.edges.shape}")
        if self.flow.ndim != 2 or self.flow.shape[1] != 392:
            raise ValueError(f"flow must be (N, 392), got {self.flow.shape}")

    def __len__(self) -> int:
        return len(self.edges)

    def select(self, mask: np.ndarray) -> Frames:
        """The rows where `mask` (bool (N,) or an index array) holds, every label kept with its row."""
        return Frames(**{f.name: getattr(self, f.name)[mask] for f in fields(self)})

    def is_phase(self, *names: str) -> np.ndarray:
        return np.isin(self.phase, [PHASE_CODE[n] for n in names])

    @property
    def pointing(self) -> np.ndarray:
        """Rows whose truth has a pointed angle and a pointing phase (transport or hold)."""
        return self.is_phase("transport", "hold") & np.isfinite(self.angle_rad)

    @property
    def still(self) -> np.ndarray:
        """Rows where nobody points and no gesture is on its way: no person, or a hand at rest in a clip that never
        points. The rest frames before a reach are not among them: robot_sim's natural reach starts with the hand
        raised and retracted along the pointing line, ready to point, which one still image cannot tell from
        pointing; the edge net neither learns silence from them nor calibrates its threshold on them."""
        pointing_clips = np.unique(self.gesture[self.is_phase("transport", "hold", "retract")])
        return self.is_phase("none") | (self.is_phase("rest") & ~np.isin(self.gesture, pointing_clips))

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
        edges = self.edges.reshape(n, 7, 7, 4)[:, :, ::-1, :][..., [0, 3, 2, 1]].reshape(n, 196)
        flow = self.flow.reshape(n, 7, 7, 8)[:, :, ::-1, :][..., [(4 - k) % 8 for k in range(8)]].reshape(n, 392)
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
            missing = {f.name for f in fields(Frames)} - set(data.files)
            if missing:
                raise ValueError(f"dataset {npz} lacks arrays {sorted(missing)}")
            frames = Frames(**{f.name: data[f.name] for f in fields(Frames)})
        meta_path = path.with_suffix(".json")
        config = json.loads(meta_path.read_text()) if meta_path.is_file() else {}
        return frames, config
