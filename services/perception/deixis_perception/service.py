"""The perception service: camera frames in, the objects seen by colour out, one Objects per frame.

Each accepted frame is answered with exactly one `Objects` stamped with the frame's stamp; an empty list is the
explicit "nothing seen". A frame of the wrong size or encoding (mono8 has no colour to mask) is rejected: it is
counted (`rejected` on the camera key, and `frames_rejected` in `deixis status`), logged with its reason
(rate-limited) and answered with nothing, since nothing was looked at; the service goes on. Only this module
knows the bus.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import msgspec
import numpy as np

from deixis_proto import OBJECTS, CameraFrame, Objects
from deixis_proto.messages import MAX_OBJECTS
from deixis_runtime import ServiceConfig
from deixis_runtime.frame_service import FrameService

from .detector import PerceptionParams, detect_objects

_D = PerceptionParams()


@dataclass(frozen=True)
class PerceptionConfig(ServiceConfig):
    """The frames accepted and the objects to find (see deixis_perception.detector.PerceptionParams)."""

    width_px: int = field(default=320, metadata={"help": "working width (same-aspect frames resized); 0: any"})
    height_px: int = field(default=240, metadata={"help": "working height (see width_px); 0: any height"})
    encodings: tuple[str, ...] = field(default=("rgb8", "bgr8"), metadata={"help": "colour encodings accepted"})
    objects: tuple[str, ...] = field(
        default=_D.objects, metadata={"help": "objects as name:hLO-HI:sLO-HI:vLO-HI (OpenCV HSV, hue 0..179)"}
    )
    open_px: int = field(default=_D.open_px, metadata={"help": "opening disc that removes specks (0: none)"})
    close_px: int = field(default=_D.close_px, metadata={"help": "closing disc that fills highlights (0: none)"})
    min_area_px: float = field(default=_D.min_area_px, metadata={"help": "smallest blob reported"})
    max_blobs: int = field(default=_D.max_blobs, metadata={"help": "blobs reported per object, largest first"})

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.width_px < 0 or self.height_px < 0:
            raise ValueError(f"width_px and height_px must be >= 0, got {self.width_px}x{self.height_px}")
        bad = [e for e in self.encodings if e not in ("rgb8", "bgr8")]
        if bad or not self.encodings:
            raise ValueError(f"encodings must be some of rgb8, bgr8 (colour is needed), got {self.encodings}")
        self.params  # noqa: B018  (the detector's own checks, at load time)
        if len(self.objects) * self.max_blobs > MAX_OBJECTS:  # what it could report must fit the contract
            raise ValueError(f"objects x max_blobs = {len(self.objects)} x {self.max_blobs} may exceed the "
                             f"{MAX_OBJECTS} objects an Objects message holds")

    @property
    def params(self) -> PerceptionParams:
        return PerceptionParams(objects=self.objects, open_px=self.open_px, close_px=self.close_px,
                                min_area_px=self.min_area_px, max_blobs=self.max_blobs)


class PerceptionService(FrameService):
    """CAMERA -> OBJECTS, one per accepted frame, stamped with the frame's stamp."""

    name = "perception"
    config_cls = PerceptionConfig
    config: PerceptionConfig

    def setup(self) -> None:
        super().setup()
        self.detector = self.config.params  # not self.params: Service.params() answers the params queryable
        self.out = self.bus.publisher(OBJECTS)

    def accepts(self) -> tuple[int | None, int | None, tuple[str, ...]]:
        cfg = self.config
        return cfg.width_px or None, cfg.height_px or None, cfg.encodings

    def answer(self, frame: CameraFrame, rgb: np.ndarray) -> None:
        """The objects seen in one frame (an empty list: nothing seen), in the frame's own pixels."""
        objects = detect_objects(rgb, self.detector)
        if self.frame_scale != 1.0:  # seen at the working size: back to the frame's pixels
            k = 1.0 / self.frame_scale
            objects = [msgspec.structs.replace(
                o, px=(o.px[0] * k, o.px[1] * k), area_px=o.area_px * k * k,
                distance_px=None if o.distance_px is None else o.distance_px * k) for o in objects]
        self.out.put(Objects(stamp=frame.stamp, objects=objects))

    def answer_colourless(self, frame: CameraFrame) -> bool:
        """A mono8 frame: the colour the objects are found by is not there, so the answer is "nothing seen"."""
        self.bus.rejections.warning(f"{self.camera_key}:mono8", f"frame {frame.stamp.seq}: mono8 has no colour; "
                                    "answering no objects")
        self.out.put(Objects(stamp=frame.stamp, objects=[]))
        return True
