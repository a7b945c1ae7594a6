"""viewer: everything on the bus, live in Rerun's web viewer (or an .rrd file, or another Rerun server).

The one place that imports rerun. Callbacks only queue messages; the service's own thread logs them, so the
timeline context (`trial`, `frame`, `sim_time`, `step`) is set in one thread and a burst of messages never
blocks a Zenoh thread. Camera frames come newest-only: the viewer skips frames rather than lag. The `trial` timeline
(stamp.trial) sits beside `frame` and `sim_time`, which restart in every trial: without it a looping robot's
trials would all pile up on 0-2 s; the space x time pictures start afresh with each trial.
"""

from __future__ import annotations

import queue
import uuid
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from deixis_proto import (
    ACTIVATION,
    CAMERA,
    EDGES,
    FLOW,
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
)
from deixis_runtime import Service, ServiceConfig
from deixis_runtime.frames import FrameRejected, frame_to_rgb

from .scene import History, angle_arrow, edge_maps, flow_vectors, rf_centres

# the fields service's element names (services/fields/deixis_fields/models/paper.toml) and their titles
FIELD_TITLES = {"p": "perception field", "ptr": "pointing field", "a": "attention field", "s": "saccade motor field"}


@dataclass(frozen=True)
class ViewerConfig(ServiceConfig):
    serve: bool = field(default=True, metadata={"help": "serve the web viewer (gRPC + page) from this process"})
    grpc_port: int = field(default=9876, metadata={"help": "Rerun gRPC port (the data)"})
    bind_ip: str = field(default="127.0.0.1", metadata={
        "help": "address the gRPC data port binds (0.0.0.0: every interface, as in a container)"})
    web_port: int = field(default=9090, metadata={"help": "web viewer port (the page)"})
    memory_limit: str = field(default="512MiB", metadata={"help": "server buffer for late viewers"})
    connect_url: str | None = field(default=None, metadata={"help": "log into this Rerun server instead"})
    save_path: str | None = field(default=None, metadata={"help": "also write an .rrd file here"})
    recording_id: str | None = field(default=None, metadata={"help": "shared recording id (default: random)"})
    camera_rate_hz: float = field(default=30.0, metadata={"help": "at most this many camera images per second"})
    history_rows: int = field(default=400, metadata={"help": "rows of each field's space x time picture"})
    spacetime_every: int = field(default=3, metadata={"help": "redraw the space x time pictures every N snapshots"})

    def __post_init__(self) -> None:
        super().__post_init__()
        for name in ("grpc_port", "web_port"):
            if not 0 < getattr(self, name) < 65536:
                raise ValueError(f"{name} must be a TCP port, got {getattr(self, name)}")
        if self.camera_rate_hz <= 0:
            raise ValueError("camera_rate_hz must be > 0")
        if self.history_rows < 1 or self.spacetime_every < 1:
            raise ValueError("history_rows and spacetime_every must be >= 1")


def blueprint() -> rrb.Blueprint:
    fields = [rrb.TensorView(origin=f"fields/{n}/spacetime", name=t) for n, t in FIELD_TITLES.items()]
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Vertical(
                rrb.Spatial2DView(origin="camera", name="camera"),
                rrb.Horizontal(rrb.TensorView(origin="features/edges", name="edges (4 x 7 x 7)"),
                               rrb.Spatial2DView(origin="features/flow", name="flow")),
                row_shares=[2, 1],
            ),
            rrb.Vertical(*fields, name="fields (time x space)"),
            rrb.Vertical(
                rrb.BarChartView(origin="fields/now", name="fields now"),
                rrb.TimeSeriesView(origin="nodes", name="nodes"),
                rrb.TimeSeriesView(origin="pointing", name="pointed angles"),
                rrb.TextLogView(origin="events", name="saccades"),
            ),
            column_shares=[3, 3, 2],
        ),
        collapse_panels=True,
    )


class ViewerService(Service):
    """Subscribes to every topic and logs it to Rerun."""

    name = "viewer"
    config_cls = ViewerConfig

    def setup(self) -> None:
        cfg: ViewerConfig = self.config  # type: ignore[assignment]
        self.rec = rr.RecordingStream("deixis", recording_id=cfg.recording_id or str(uuid.uuid4()))
        self.url = None
        if cfg.connect_url:
            self.rec.connect_grpc(cfg.connect_url, default_blueprint=blueprint())
        elif cfg.serve:
            # A sink rather than serve_grpc(), which binds every interface: the data stays on loopback unless asked.
            sink = rr.GrpcServerSink(bind_ip=cfg.bind_ip, port=cfg.grpc_port, server_memory_limit=cfg.memory_limit)
            self.rec.set_sinks(sink, default_blueprint=blueprint())
            self.url = sink.uri
            rr.serve_web_viewer(web_port=cfg.web_port, open_browser=False, connect_to=self.url)
            self.log.info("web viewer: http://127.0.0.1:%d/?url=%s", cfg.web_port, self.url.replace("://", "%3A%2F%2F"))
        if cfg.save_path:
            self.rec.save(cfg.save_path, default_blueprint=blueprint())
        self.inbox: queue.Queue[Message] = queue.Queue(maxsize=10000)
        self.frames = self.bus.mailbox(CAMERA)
        for topic in (EDGES, FLOW, OBJECTS, POINTING, ACTIVATION, SACCADE, GAZE, TRUTH):
            self.bus.subscribe(topic, self._enqueue)
        self.histories: dict[str, History] = {}
        self.size = (320, 240)
        self.last_image_t = -1e9
        self.logged = 0
        self.snapshots = 0
        self.activation_trial = -1
        self.handlers = {
            EdgeFeatures: self._edges, FlowFeatures: self._flow, Objects: self._objects,
            PointingEstimate: self._pointing, FieldActivation: self._activation, SaccadeCommand: self._saccade,
            EyeState: self._gaze, SceneTruth: self._truth,
        }
        self._static()

    def _enqueue(self, msg: Message) -> None:
        try:
            self.inbox.put_nowait(msg)
        except queue.Full:
            self.bus.counters.add("viewer/inbox", "skipped")

    def _static(self) -> None:
        w, h = self.size
        self.rec.log("camera/fovea", rr.Boxes2D(mins=[(w - 168) / 2, (h - 168) / 2], sizes=[168, 168],
                                                 colors=[(255, 255, 255, 90)]), static=True)
        self.rec.log("nodes/r", rr.SeriesLines(names="reset r", colors=[(230, 60, 60)]), static=True)
        self.rec.log("nodes/x", rr.SeriesLines(names="fixation x", colors=[(60, 160, 230)]), static=True)
        self.rec.log("nodes/g", rr.SeriesLines(names="gaze change g", colors=[(90, 200, 90)]), static=True)

    def run(self) -> None:
        while not self.stopping.is_set():
            frame = self.frames.get(timeout_s=0.02)
            if frame is not None:
                self._camera(frame)
            for _ in range(200):
                try:
                    msg = self.inbox.get_nowait()
                except queue.Empty:
                    break
                self._dispatch(msg)

    def info(self) -> dict[str, Any]:
        out = super().info()
        out.update(url=self.url, logged=self.logged)
        return out

    def _time(self, msg: Message, step: int | None = None) -> None:
        stamp = msg.stamp  # type: ignore[attr-defined]
        self.rec.set_time("trial", sequence=stamp.trial)
        self.rec.set_time("frame", sequence=stamp.seq)
        self.rec.set_time("sim_time", duration=stamp.sim_time_s)
        if step is not None:
            self.rec.set_time("step", sequence=step)
        self.logged += 1

    def _camera(self, f: CameraFrame) -> None:
        if f.stamp.sim_time_s - self.last_image_t < 1.0 / self.config.camera_rate_hz and f.stamp.seq:
            return
        self.last_image_t = f.stamp.sim_time_s
        try:
            img = frame_to_rgb(f, encodings=("rgb8", "bgr8", "mono8"))
        except FrameRejected as e:
            self.bus.rejections.warning("viewer:frame", f"camera frame not shown: {e}")
            return
        self._time(f)
        self.size = (f.width, f.height)
        self.rec.log("camera/image", rr.Image(img))

    def _dispatch(self, msg: Message) -> None:
        self.handlers[type(msg)](msg)

    def _edges(self, m: EdgeFeatures) -> None:
        self._time(m)
        self.rec.log("features/edges", rr.Tensor(edge_maps(m.values), dim_names=["orientation", "row", "col"]))

    def _flow(self, m: FlowFeatures) -> None:
        self._time(m)
        if not m.valid:
            self.rec.log("features/flow", rr.Clear(recursive=True))
            return
        w, h = self.size
        self.rec.log("features/flow", rr.Arrows2D(origins=rf_centres(w, h), vectors=flow_vectors(m.values) * 3))

    def _objects(self, m: Objects) -> None:
        self._time(m)
        if m.objects:
            self.rec.log("camera/objects", rr.Points2D([o.px for o in m.objects], radii=6,
                                                       labels=[o.name for o in m.objects]))
            self.rec.log("angles/object", rr.Scalars(m.objects[0].angle_rad))
        else:
            self.rec.log("camera/objects", rr.Clear(recursive=False))

    def _pointing(self, m: PointingEstimate) -> None:
        self._time(m)
        w, h = self.size
        for name, angle, colour in (("edge", m.edge_angle_rad, (255, 170, 0)), ("flow", m.flow_angle_rad,
                                                                               (0, 200, 255))):
            if m.gesture and angle is not None:
                origin, vec = angle_arrow(angle, w, h, 80)
                self.rec.log(f"camera/pointing/{name}", rr.Arrows2D(origins=[origin], vectors=[vec], colors=[colour]))
                self.rec.log(f"pointing/{name}", rr.Scalars(angle))
            else:
                self.rec.log(f"camera/pointing/{name}", rr.Clear(recursive=False))

    def _activation(self, m: FieldActivation) -> None:
        self._time(m, m.step)
        new_trial = m.step == 0 or m.stamp.trial != self.activation_trial
        self.activation_trial = m.stamp.trial
        self.snapshots = 0 if new_trial else self.snapshots + 1
        redraw = self.snapshots % self.config.spacetime_every == 0
        for name, values in m.fields.items():
            hist = self.histories.setdefault(name, History(self.config.history_rows))
            if new_trial:
                hist.clear()
            hist.add(values)
            self.rec.log(f"fields/now/{name}", rr.BarChart(np.asarray(values, np.float32)))
            if redraw:
                self.rec.log(f"fields/{name}/spacetime",
                             rr.Tensor(hist.image(), dim_names=["time", "x"], value_range=[-15.0, 10.0]))
        for name, value in m.nodes.items():
            self.rec.log(f"nodes/{name}", rr.Scalars(value))

    def _saccade(self, m: SaccadeCommand) -> None:
        self._time(m, m.onset_step)
        self.rec.log("events", rr.TextLog(f"saccade to {m.angle_rad:.3f} rad at step {m.onset_step} "
                                          f"(trial {m.stamp.trial})"))

    def _gaze(self, m: EyeState) -> None:
        self._time(m)
        self.rec.log("gaze/pan", rr.Scalars(m.pan_rad))
        self.rec.log("gaze/tilt", rr.Scalars(m.tilt_rad))

    def _truth(self, m: SceneTruth) -> None:
        self._time(m)
        self.rec.log("truth/ball_angle", rr.Scalars(m.ball_angle_rad))
        if m.pointed_angle_rad is not None:
            self.rec.log("truth/pointed_angle", rr.Scalars(m.pointed_angle_rad))

    def teardown(self) -> None:
        self.rec.flush()
