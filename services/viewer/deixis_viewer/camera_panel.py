"""The camera panel's drawing: the image, the fovea, the feature glyphs, the objects and the pointed directions.

Why apart from the service: it is the one part of the viewer that knows the image's geometry, and since proto v3
that geometry moves: the features are cut, and head-centred angles measured, around the frame's `ahead_px`
(where the person is), which a saccade shifts; the zoom panel follows it through the `camera/zoom` transform
logged with the fovea box (layout.py says why a transform and not new bounds). Where and how large the fovea is
comes from the features service itself (each EdgeFeatures' `fovea_box_px`), so a features stage run with another
`fovea_px` is drawn as it cuts; before it has said, the box is its config's default, scaled to the frame. A
mixin of ViewerService (it uses the service's recording, settings, throttle and marks), so the handlers keep
their names.
"""

from __future__ import annotations

import math
import time
from functools import cache
from typing import Any

import cv2
import numpy as np
import rerun as rr

from deixis_proto import CameraFrame, EdgeFeatures, FlowFeatures, Objects, PointingEstimate, Stamped, head_angle
from deixis_runtime.frames import FrameRejected, frame_to_rgb

from .layout import ZOOM, zoom_transform
from .scene import (
    EDGE_RGB,
    FLOW_RGB,
    OBJECT_RGB,
    Box,
    angle_arrow,
    clock_stripe,
    edge_glyphs,
    flow_vectors,
    fovea_box,
    rf_centres,
    sent_label,
)
from .settings import ViewerConfig


@cache
def _features_default() -> tuple[int, int]:
    """The features service's default fovea side and working height (its config's defaults), for the frames
    before it has said where it cut the fovea: imported here, once, so the viewer states no size of its own."""
    from deixis_features.service import FeaturesConfig

    cfg = FeaturesConfig()
    return cfg.fovea_px, cfg.height_px


class CameraPanel:
    """The camera panel's handlers; `size` and `ahead` are the newest frame's size and `ahead_px`."""

    rec: Any
    config: ViewerConfig
    bus: Any
    marks: dict[tuple[int, int, int], float | None]
    size: tuple[int, int]
    ahead: tuple[float, float] | None
    fovea: Box | None  # where the features service last said it cut the fovea, in the frame's pixels
    angles: dict[str, float]
    latest_only: bool  # a live page: the newest picture only (service.py)
    image_scale = 1  # camera image pixels per frame pixel's 1/N: the transform logged at camera/image

    # The service's (ViewerService overrides each): the timelines, the throttle, the image encoding.
    def _time(self, msg: Stamped, step: int | None = None) -> None:
        raise NotImplementedError

    def _due(self, what: str, msg: Stamped, rate_hz: float) -> bool:
        raise NotImplementedError

    def _picture(self, rgb: np.ndarray, quality: int) -> rr.Image | rr.EncodedImage:
        raise NotImplementedError

    def _show(self, path: str, what: Any) -> None:
        raise NotImplementedError

    def _hide(self, path: str, empty: Any) -> None:
        raise NotImplementedError

    def _box(self) -> Box:
        """The fovea: as the features service last said, else its default side scaled to this frame, around the
        frame's `ahead_px`."""
        if self.fovea is not None:
            return self.fovea
        side, working_height = _features_default()
        w, h = self.size
        return fovea_box(w, h, round(side * h / working_height), self.ahead)

    def _fovea_box(self) -> None:
        """The fovea where the features service cuts it: around the frame's `ahead_px` (the person), which
        moves with every saccade (proto v3); and the zoom panel's coordinates moved and scaled with it."""
        x0, y0, side = box = self._box()
        self.rec.log("camera/fovea", rr.Boxes2D(mins=[x0, y0], sizes=[side, side],
                                                 colors=[(255, 255, 255, 90)]), static=True)  # newest wins
        (zx, zy), scale = zoom_transform(box)
        self.rec.log(ZOOM, rr.Transform3D(translation=[zx, zy, 0], scale=scale), static=True)

    def _camera(self, f: CameraFrame) -> None:
        if not self._due("camera", f, self.config.camera_rate_hz):
            return
        try:
            img = frame_to_rgb(f, encodings=("rgb8", "bgr8", "mono8"))
        except FrameRejected as e:
            self.bus.rejections.warning("viewer:frame", f"camera frame not shown: {e}")
            return
        if img.ndim == 2:
            img = np.repeat(img[..., None], 3, axis=2)
        if self.config.clock_stripe or self.config.live:
            img = img.copy()
        if self.config.clock_stripe:
            clock_stripe(img, time.time())
        scale = self.config.live_camera_scale if self.latest_only else 1
        if scale > 1:  # a quarter of the pixels at 2: the page scales it back through the image's own transform
            img = cv2.resize(img, (max(1, img.shape[1] // scale), max(1, img.shape[0] // scale)),
                             interpolation=cv2.INTER_AREA)
        if scale != self.image_scale:
            self.image_scale = scale
            self.rec.log("camera/image", rr.Transform3D(scale=[scale, scale, 1]), static=True)
        if self.config.live:
            sent_label(img, time.time(), f"trial {f.stamp.trial}  t {f.stamp.sim_time_s:.1f} s")
        self._time(f)
        ahead = None if f.ahead_px is None else (float(f.ahead_px[0]), float(f.ahead_px[1]))
        moved = ahead != self.ahead or (f.width, f.height) != self.size
        self.size, self.ahead = (f.width, f.height), ahead
        if moved and self.fovea is None:  # once the features have said, their messages move the box
            self._fovea_box()
        self._show("camera/image", self._picture(img, self.config.jpeg_quality))

    def _edges(self, m: EdgeFeatures) -> None:
        box = None if m.fovea_box_px is None else (float(m.fovea_box_px[0]), float(m.fovea_box_px[1]),
                                                   float(m.fovea_box_px[2]))
        if box is not None and box != self.fovea:
            self.fovea = box
            self._fovea_box()
        if not self._due("edges", m, self.config.features_rate_hz):
            return
        self._time(m)
        segs, strength = edge_glyphs(m.values, self._box())
        level = (90 + 165 * strength).astype(np.uint8)  # dim to bright yellow by relative strength
        self._show("camera/features/edges", rr.LineStrips2D(
            segs, radii=1.0, colors=np.stack([level, level, np.full_like(level, 40)], axis=1)))

    def _flow(self, m: FlowFeatures) -> None:
        if not m.valid:
            self._time(m)
            self._hide("camera/features/flow", rr.Arrows2D(origins=np.zeros((0, 2)), vectors=np.zeros((0, 2))))
            return
        if not self._due("flow", m, self.config.features_rate_hz):
            return
        self._time(m)
        v = flow_vectors(m.values)
        self._show("camera/features/flow", rr.Arrows2D(origins=rf_centres(self._box()), vectors=v * 3,
                                                          radii=0.6,
                                                          colors=[FLOW_RGB]))

    def _objects(self, m: Objects) -> None:
        if m.objects:  # the fields' marks keep every frame's, head-centred as the fields take them
            self.marks[OBJECT_RGB] = head_angle(m.objects[0], self.ahead)  # as the fields take it
        if m.objects and not self._due("objects", m, self.config.features_rate_hz):
            return
        self._time(m)
        if m.objects:
            o = m.objects[0]
            self._show("camera/objects", rr.Points2D([ob.px for ob in m.objects], radii=7, colors=[OBJECT_RGB],
                                                       labels=[ob.name for ob in m.objects]))
            self.angles["object"] = o.angle_rad  # logged with the nodes (service.py)
        else:
            self.marks[OBJECT_RGB] = None
            self.angles["object"] = math.nan
            self._hide("camera/objects", rr.Points2D(np.zeros((0, 2), np.float32)))

    def _pointing(self, m: PointingEstimate) -> None:
        drawn = self._due("pointing", m, self.config.features_rate_hz)
        if drawn:
            self._time(m)
        w, h = self.size
        arrows: list[tuple[np.ndarray, np.ndarray, tuple[int, int, int], str]] = []
        for name, angle, colour in (("edge", m.edge_angle_rad, EDGE_RGB), ("flow", m.flow_angle_rad, FLOW_RGB)):
            shown = angle if m.gesture else None
            self.marks[colour] = shown
            self.angles[name] = math.nan if shown is None else shown  # logged with the nodes (service.py)
            if shown is not None:
                origin, vec = angle_arrow(shown, w, h, 90, self.ahead)  # from the hand: where the fovea is
                arrows.append((origin, vec, colour, f"{name}-NN"))
        if not drawn:
            return
        if arrows:  # both networks' arrows as one entity: one chunk per flush, fewer for the page
            self._show("camera/pointing", rr.Arrows2D(origins=[a[0] for a in arrows], vectors=[a[1] for a in arrows],
                                                        colors=[a[2] for a in arrows], radii=1.5,
                                                        labels=[a[3] for a in arrows]))
        else:
            self._hide("camera/pointing", rr.Arrows2D(origins=np.zeros((0, 2)), vectors=np.zeros((0, 2))))
