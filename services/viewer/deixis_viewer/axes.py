"""The fixed furniture of the fields' panels (axis ticks in rad), and two small helpers of the service's shell
(a JPEG encoding, a free-port check).

Logged static, once per field geometry (x range, samples): it never changes while the geometry holds, so it
costs the browser nothing per frame. The pictures are drawn at half the samples (151 of 301 columns).
"""

from __future__ import annotations

import socket
from collections.abc import Iterable

import cv2
import numpy as np
import rerun as rr

from .scene import U_RANGE, angle_column

TICKS = ((-np.pi, "-π"), (-3 * np.pi / 4, "-3π/4"), (-np.pi / 2, "-π/2"), (-np.pi / 4, "-π/4"), (0.0, "0 rad"))


def log_axes(rec: rr.RecordingStream, x_min: float, x_max: float, samples: int, rows: int,
             fields: Iterable[str], now: bool = True) -> None:
    """Axis ticks in rad under the space x time picture of each of `fields` and, with `now`, on the 'fields now'
    plot (once per geometry, and once for a field that appears later)."""
    placed = [(a, t, c) for a, t in TICKS if (c := angle_column(a, x_min, x_max, samples)) is not None]
    ticks = [(a, t) for a, t, _ in placed]
    cols = [c for _, _, c in placed]
    for name in fields:
        rec.log(f"fields/{name}/spacetime/ticks", rr.Points2D(
            [(c / 2, rows + 6) for c in cols] + [(-12, 2), (-12, rows - 2)], radii=1.5,
            labels=[t for _, t in ticks] + ["older", "now"], colors=[(110, 110, 110)], show_labels=True),
            static=True)
    if not now:
        return
    zero = np.array([[x_min * 100, 0.0], [x_max * 100, 0.0]], np.float32)
    rec.log("fields/now/zero", rr.LineStrips2D([zero], colors=[(160, 160, 160)], radii=0.4), static=True)
    rec.log("fields/now/ticks", rr.Points2D(
        [(a * 100, -U_RANGE[0] * 10 + 8) for a, _ in ticks] + [(x_min * 100 - 12, -50), (x_min * 100 - 12, 50)],
        labels=[t for _, t in ticks] + ["u=+5", "u=-5"], radii=1.0, show_labels=True, colors=[(110, 110, 110)]),
        static=True)



def port_free(ip: str, port: int) -> bool:
    """Whether a server could listen on `ip:port` now. With SO_REUSEADDR, as Rerun's server binds: the connections
    a killed server left in TIME_WAIT (the viewer's own gRPC sink's, at least) do not hold the port."""
    with socket.socket() as s:
        s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            s.bind((ip, port))
        except OSError:
            return False
    return True


def jpeg(rgb: np.ndarray, quality: int) -> rr.EncodedImage:
    _ok, buf = cv2.imencode(".jpg", np.ascontiguousarray(rgb[..., ::-1]), [cv2.IMWRITE_JPEG_QUALITY, quality])
    return rr.EncodedImage(contents=buf.tobytes(), media_type="image/jpeg")
