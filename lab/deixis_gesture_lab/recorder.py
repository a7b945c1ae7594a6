"""One clip's kept frames turned into labelled feature rows, the same way for every kind of clip.

Why one recorder: a pointing clip and a clip whose eyes turn away are rendered on different schedules, but
their rows must be built by the very same code path (the features core's `edge_features` and one
`FlowTracker` fed every rendered frame in order, so a kept frame's flow comes from its real previous frame),
or the nets would learn the difference between two code paths instead of the scenes.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from deixis_proto import EDGE_FEATURES, FLOW_FEATURES

from .frames import PHASE_CODE, Frames


class Recorder:
    """Feeds rendered frames to the features core and keeps the rows of the frames asked for."""

    KEYS = ("edges", "flow", "valid", "angle", "phase", "tip", "motion", "t_frac", "view")

    def __init__(self) -> None:
        from deixis_features.edges import edge_features
        from deixis_features.flow import FlowTracker
        from deixis_features.params import FeatureParams

        self._edge_features = edge_features
        self.params = FeatureParams()
        self.tracker = FlowTracker(self.params)
        self.rows: dict[str, list[Any]] = {k: [] for k in self.KEYS}
        self._prev_tip: tuple[int, Any] = (-2, None)

    def see(self, sim: Any, n: int, keep: bool, t_frac: float = 0.0, view: int = 0,
            label: bool = True) -> None:
        """Render frame `n` of `sim` now, update the flow, and keep a row for it if `keep`.

        `label` False stores no pointed angle (NaN): the frame is a negative whatever the person does (the eyes
        have turned away from the hand)."""
        rgb = sim.render()
        truth = sim.truth()
        flow = self.tracker.update(rgb, n)
        tip = truth["fingertip_px"]
        if keep:
            r = self.rows
            r["edges"].append(self._edge_features(rgb, self.params))
            r["flow"].append(flow if flow is not None else np.zeros(FLOW_FEATURES, np.float32))
            r["valid"].append(flow is not None)
            angle = truth["pointed_angle_rad"] if label else None
            r["angle"].append(np.nan if angle is None else angle)
            r["phase"].append(PHASE_CODE[truth["phase"]])
            r["tip"].append((np.nan, np.nan) if tip is None else tip)
            moved = np.nan
            if self._prev_tip[0] == n - 1 and tip is not None and self._prev_tip[1] is not None:
                moved = math.hypot(tip[0] - self._prev_tip[1][0], tip[1] - self._prev_tip[1][1])
            r["motion"].append(moved)
            r["t_frac"].append(t_frac)
            r["view"].append(view)
        self._prev_tip = (n, tip)

    def frames(self, actor: int, gesture: int, family: int) -> Frames:
        """The kept rows as a Frames block, every row tagged with the clip's actor, gesture and family."""
        r = self.rows
        count = len(r["edges"])
        return Frames(
            edges=np.asarray(r["edges"], dtype=np.float32).reshape(count, EDGE_FEATURES),
            flow=np.asarray(r["flow"], dtype=np.float32).reshape(count, FLOW_FEATURES),
            flow_valid=np.asarray(r["valid"], dtype=bool), angle_rad=np.asarray(r["angle"], dtype=np.float32),
            phase=np.asarray(r["phase"], dtype=np.int8),
            fingertip_px=np.asarray(r["tip"], dtype=np.float32).reshape(count, 2),
            motion_px=np.asarray(r["motion"], dtype=np.float32),
            actor=np.full(count, actor, dtype=np.int32), gesture=np.full(count, gesture, dtype=np.int32),
            family=np.full(count, family, dtype=np.int8), t_frac=np.asarray(r["t_frac"], dtype=np.float32),
            view=np.asarray(r["view"], dtype=np.int8),
        )
