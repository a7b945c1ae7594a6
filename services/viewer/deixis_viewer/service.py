"""viewer: everything on the bus, live in Rerun's web viewer (or an .rrd file, or another Rerun server).

The one place that imports rerun. Callbacks only queue messages; the service's own thread logs them, so the
timeline context is set in one thread and a burst of messages never blocks a Zenoh thread. Camera frames come
newest-only. Timelines: `trial` (stamp.trial) and, in experiment recordings, `scenario` (the order in which
scenarios appeared) beside `frame`, `sim_time` and `step`, which restart in every trial; Rerun's own `log_time`
is the monotonic one a live view follows.

The history is bounded by rate, not by hope: the browser keeps everything temporal it receives until its ~2.3 GB
limit, so pictures are throttled per entity in sim time (camera, features, fields now, the space x time pictures
each at their own rate) and the gRPC server's buffer for late viewers is capped (`memory_limit`). In live mode
(settings.py) a page shows now: every picture is logged static, so the page's store holds the newest of each and
drops the one before (static data shadows and replaces), at most `live_rate_hz`, the camera at a reduced size;
only the small series
(nodes, angles, the text log) are on the timeline, in a short visible window (layout.py).
"""

from __future__ import annotations

import math
import queue
import time
import uuid
from collections.abc import Callable
from typing import Any

import numpy as np
import rerun as rr

from deixis_proto import (
    ACTIVATION,
    CAMERA,
    EDGES,
    GAZE,
    OBJECTS,
    POINTING,
    SACCADE,
    TRUTH,
    CameraFrame,
    EdgeFeatures,
    EyeState,
    FieldActivation,
    FlowFeatures,
    Message,
    Objects,
    PointingEstimate,
    SaccadeCommand,
    SceneTruth,
    Stamped,
)
from deixis_proto import FLOW as FLOW_TOPIC
from deixis_runtime import Service

from .axes import jpeg, port_free
from .camera_panel import CameraPanel
from .guard import Guard
from .layout import NOW_LINES
from .panels import Panels
from .scene import (
    EDGE_RGB,
    FLOW_RGB,
    OBJECT_RGB,
    TARGET_RGB,
    Box,
    History,
    angle_arrow,
    angle_column,
    fields_now,
)
from .server import RerunServer
from .settings import ViewerConfig
from .throttle import Throttle
from .urls import grpc_url, web_url

__all__ = ["ViewerConfig", "ViewerService"]

# the angles panel's series, in the order of its one entity's rows (object, the two networks, saccades)
ANGLES = {"object": OBJECT_RGB, "edge": EDGE_RGB, "flow": FLOW_RGB, "saccade": TARGET_RGB}
# the throttled pictures a live page gets at most `live_rate_hz` of (the series keep their own rate)
PICTURES = frozenset({"camera", "edges", "flow", "objects", "pointing", "now", "spacetime"})
PORT_WAIT_S = 5.0  # for a port to free before it counts as taken by another program


class ViewerService(CameraPanel, Service):
    """Subscribes to every topic and logs it to Rerun."""

    name = "viewer"
    config_cls = ViewerConfig
    publishes = ()
    subscribes = (CAMERA, EDGES, FLOW_TOPIC, OBJECTS, POINTING, ACTIVATION, SACCADE, GAZE, TRUTH)
    config: ViewerConfig

    def setup(self) -> None:
        cfg = self.config
        self.rec = rr.RecordingStream("deixis", recording_id=cfg.recording_id or str(uuid.uuid4()),
                                      batcher_config=rr.ChunkBatcherConfig(flush_tick=cfg.flush_tick_s))
        self.url: str | None = None
        self.web_url: str | None = None
        self.panels = Panels(cfg.history_rows, self.log)
        self.server: RerunServer | None = None
        sinks: list[Any] = []
        if cfg.connect_url:
            sinks.append(rr.GrpcSink(cfg.connect_url))
        elif cfg.serve:
            for what, port in (("grpc_port", cfg.grpc_port), ("web_port", cfg.web_port)):
                if not self._port_frees(cfg.bind_ip, port):
                    raise OSError(f"{what} {port} is already taken (another viewer?); move it with deixis up "
                                       f"--viewer-{what.split('_')[0]}-port N or [viewer] {what} in the config")
            # The page and the data from Rerun's CLI in a child (server.py): the in-process web server binds every
            # interface, the CLI binds bind_ip (loopback unless asked), both ports.
            self.server = RerunServer(cfg.bind_ip, cfg.grpc_port, cfg.web_port, cfg.server_memory_limit()).start()
            self.url = grpc_url(cfg.bind_ip, cfg.grpc_port)
            sinks.append(rr.GrpcSink(self.url))
        if cfg.save_path:
            sinks.append(rr.FileSink(cfg.save_path))
        if sinks:  # all at once: save() after a server sink would replace it (the page then shows no data)
            self.rec.set_sinks(*sinks, default_blueprint=self.panels.layout())
        if self.server is not None and self.url is not None:
            self.web_url = web_url(cfg.web_port, self.url, self.server.host)
            self.log.info("web viewer: %s", self.web_url)
        self.inbox: queue.Queue[Message] = queue.Queue(maxsize=10000)
        self.frames = self.bus.mailbox(CAMERA)
        for topic in (EDGES, FLOW_TOPIC, OBJECTS, POINTING, ACTIVATION, SACCADE, GAZE, TRUTH):
            self.bus.subscribe(topic, self._enqueue)
        self.histories: dict[str, History] = {}
        self.size = (320, 240)
        self.ahead: tuple[float, float] | None = None  # the newest frame's ahead_px: where the fovea is cut
        self.fovea: Box | None = None  # the fovea as the features service last said it cut it (camera_panel.py)
        self.throttle = Throttle()
        self.guard = Guard()  # times and angles Rerun cannot take: dropped, counted (guard.py)
        self.errors = 0  # messages whose drawing raised anyway: counted, logged rate-limited, the viewer goes on
        self.logged = 0
        self.activation_trial = -1
        self.marks: dict[tuple[int, int, int], float | None] = {OBJECT_RGB: None, EDGE_RGB: None, FLOW_RGB: None}
        # gaze and truth are on no panel: sent for a recording or an analysis, not to a live page that must keep up
        self.recorded_only_sent = bool(cfg.save_path or cfg.connect_url or not cfg.live)
        # the newest picture only (static) for a live page; a recording or another server keeps the history
        self.latest_only = not self.recorded_only_sent
        self.angles: dict[str, float] = dict.fromkeys(ANGLES, math.nan)  # the newest of each, logged as one row
        self.scenarios: dict[str, int] = {}
        self.scenario: int | None = None
        self.handlers: dict[type[Message], Callable[[Any], None]] = {
            CameraFrame: self._camera, EdgeFeatures: self._edges, FlowFeatures: self._flow, Objects: self._objects,
            PointingEstimate: self._pointing, FieldActivation: self._activation, SaccadeCommand: self._saccade,
            EyeState: self._gaze, SceneTruth: self._truth,
        }
        self._static()

    @staticmethod
    def _port_frees(ip: str, port: int) -> bool:
        """Whether `ip:port` is free, or frees within PORT_WAIT_S: the server of the viewer this one replaces
        (after a crash) is still on its way out, its parent-death signal only just sent."""
        deadline = time.monotonic() + PORT_WAIT_S
        while not port_free(ip, port):
            if time.monotonic() > deadline:
                return False
            time.sleep(0.05)  # polling the port the old server holds
        return True

    def _enqueue(self, msg: Message) -> None:
        try:
            self.inbox.put_nowait(msg)
        except queue.Full:
            self.bus.counters.add("viewer/inbox", "skipped")

    def _static(self) -> None:
        self._fovea_box()
        self.panels.start(self.rec)
        # One entity per panel of series: the page ingests a few chunks per frame, one chunk per entity
        # per flush, so four angles as four entities cost it four times what one row of four does.
        self.rec.log("angles", rr.SeriesPoints(names=list(ANGLES), colors=list(ANGLES.values()),
                                               marker_sizes=[2] * len(ANGLES)), static=True)
        if self.recorded_only_sent:
            self.rec.log("gaze", rr.SeriesLines(names=["pan", "tilt"]), static=True)
            self.rec.log("truth", rr.SeriesLines(names=["ball angle", "pointed angle"]), static=True)

    def run(self) -> None:
        while not self.stopping.is_set():
            if self.server is not None and self.server.exited() is not None:  # the page and data are gone: restart
                raise RuntimeError(f"the Rerun server (pid {self.server.pid}) exited with {self.server.exited()}")
            frame = self.frames.get(timeout_s=0.02)
            if frame is not None:
                self._dispatch(frame)
            for _ in range(200):
                try:
                    msg = self.inbox.get_nowait()
                except queue.Empty:
                    break
                self._dispatch(msg)

    def info(self) -> dict[str, Any]:
        out = super().info()
        out.update(url=self.url, web_url=self.web_url, server_pid=None if self.server is None else self.server.pid,
                   logged=self.logged, errors=self.errors, **self.guard.info())
        return out

    def _time(self, msg: Stamped, step: int | None = None) -> None:
        stamp = msg.stamp
        self.rec.set_time("trial", sequence=stamp.trial)
        if self.scenario is not None:
            self.rec.set_time("scenario", sequence=self.scenario)
        self.rec.set_time("frame", sequence=stamp.seq)
        self.rec.set_time("sim_time", duration=stamp.sim_time_s)
        if step is not None:
            self.rec.set_time("step", sequence=step)
        self.logged += 1

    def _picture(self, rgb: np.ndarray, quality: int) -> rr.Image | rr.EncodedImage:
        """Raw pixels by default: the web viewer decodes a JPEG asynchronously, and under a steady stream of new
        ones on a loaded machine it kept showing its loading dots instead of the picture (the live page too, at
        2 Hz: so it sends fewer, smaller raw pictures instead)."""
        return jpeg(rgb, quality) if self.config.jpeg else rr.Image(rgb)

    def _show(self, path: str, what: Any) -> None:
        """Log a picture (an image, glyphs, marks, lines): static for a live page, so its store keeps only the
        newest and memory stays flat however long it runs; on the timeline for a recording."""
        self.rec.log(path, what, static=self.latest_only)

    def _hide(self, path: str, empty: Any) -> None:
        """Take a picture off the page: a Clear on the timeline, or an empty one of the same kind when the
        pictures are static (a temporal Clear does not reach static data, which shadows it)."""
        self._show(path, empty if self.latest_only else rr.Clear(recursive=False))

    def _due(self, what: str, msg: Stamped, rate_hz: float) -> bool:
        stamp = msg.stamp
        if self.latest_only and what in PICTURES:
            cap = self.config.live_spacetime_rate_hz if what == "spacetime" else self.config.live_rate_hz
            rate_hz = min(rate_hz, cap)
        return self.throttle.due(what, stamp.trial, stamp.sim_time_s, rate_hz)

    def _dispatch(self, msg: Message | CameraFrame) -> None:
        """Draw one message, unless the guard drops it; a drawing that raises is counted and logged
        rate-limited, never the end of the viewer."""
        if not self.guard.admit(msg):
            self.bus.rejections.warning(f"viewer:range:{type(msg).__name__}",
                                        f"{type(msg).__name__} not shown: out of range ({self.guard.info()})")
            return
        try:
            self.handlers[type(msg)](msg)
        except Exception as e:
            self.errors += 1
            self.bus.rejections.exception(f"viewer:{type(msg).__name__}", f"{type(msg).__name__} not shown: drawing "
                                          f"it failed ({self.errors} so far)", e)

    def _activation(self, m: FieldActivation) -> None:
        self._time(m, m.step)
        new_trial = m.stamp.trial != self.activation_trial
        if new_trial and self.activation_trial >= 0:
            self._hide("camera/target", rr.Points2D(np.zeros((0, 2), np.float32)))
        self.activation_trial = m.stamp.trial
        geometry = self.panels.learn(self.rec, m)
        cols = {c: angle_column(a, *geometry) for c, a in self.marks.items()}
        marks = {c: [col] for c, col in cols.items() if col is not None}
        now = self._due("now", m, self.config.now_rate_hz)
        redraw = self._due("spacetime", m, self.config.spacetime_rate_hz)
        lines: list[tuple[str, np.ndarray]] = []
        for name, raw in m.fields.items():
            values = self.guard.activations(raw)
            hist = self.histories.setdefault(name, History(self.config.history_rows))
            hist.add(values, trial_start=new_trial, marks=marks)
            if now:
                lines.append((name, fields_now(values, m.x_min_rad, m.x_max_rad)))
            if redraw:
                self._show(f"fields/{name}/spacetime/image", self._picture(hist.image()[:, ::2], 92))
        if lines:  # every field's line as one entity: one chunk per flush, not one per field
            self._show(NOW_LINES, rr.LineStrips2D([xy for _, xy in lines], radii=0.8, labels=[n for n, _ in lines],
                                                    colors=[self.panels.elements.field_colour(n) for n, _ in lines]))
        if self._due("nodes", m, self.config.scalars_rate_hz):
            # one row of every node (the layout's order, NaN for one this model lacks), and the angles' newest
            # beside it: two chunks per flush where there were seven
            self.rec.log("nodes", rr.Scalars([m.nodes.get(n, math.nan) for n in self.panels.elements.nodes]))
            self.rec.log("angles", rr.Scalars(list(self.angles.values())))
            self.angles["saccade"] = math.nan  # a saccade is one point, at the snapshot after it

    def _saccade(self, m: SaccadeCommand) -> None:
        self._time(m, m.onset_step)
        self.rec.log("events", rr.TextLog(f"trial {m.stamp.trial}: saccade to {m.angle_rad:.3f} rad at step "
                                          f"{m.onset_step}"))
        self.angles["saccade"] = m.angle_rad
        if self.panels.geometry is not None:
            col = angle_column(m.angle_rad, *self.panels.geometry)
            if col is not None:
                for hist in self.histories.values():
                    hist.mark_last(TARGET_RGB, col)
        w, h = self.size
        origin, vec = angle_arrow(m.angle_rad, w, h, 100, self.ahead)  # head-centred, as robot_sim aims it
        self._show("camera/target", rr.Points2D([origin + vec], radii=9, colors=[TARGET_RGB],
                                                  labels=["eyes go here"], show_labels=True))

    def _gaze(self, m: EyeState) -> None:
        if not self.recorded_only_sent or not self._due("gaze", m, self.config.scalars_rate_hz):
            return
        self._time(m)
        self.rec.log("gaze", rr.Scalars([m.pan_rad, m.tilt_rad]))

    def _truth(self, m: SceneTruth) -> None:
        if m.scenario not in self.scenarios:
            self.scenarios[m.scenario] = len(self.scenarios)
            self.scenario = self.scenarios[m.scenario]
            self._time(m)
            self.rec.log("events", rr.TextLog(f"scenario {self.scenario}: {m.scenario}"))
        self.scenario = self.scenarios[m.scenario]
        if not self.recorded_only_sent or not self._due("truth", m, self.config.scalars_rate_hz):
            return
        self._time(m)
        pointed = math.nan if m.pointed_angle_rad is None else m.pointed_angle_rad
        self.rec.log("truth", rr.Scalars([m.ball_angle_rad, pointed]))

    def teardown(self) -> None:
        try:
            self.rec.flush()
            if self.server is not None:
                self.rec.disconnect()  # before the server goes: no failed writes to it logged on the way out
        finally:
            if self.server is not None:
                self.server.stop()
