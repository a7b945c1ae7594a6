"""The viewer's settings, with why each default is what it is (`deixis service viewer --help` lists them).

Two modes of the page. `live` (the default) shows now and drops what the page cannot draw rather than queueing
it: the pictures are the newest only (static: the page's store keeps one of each, so its memory does not grow
with the run; Rerun 0.41's web viewer keeps everything temporal it ingests until its fixed ~2.3 GB, and its
`--memory-limit` does not reach the web build), at most `live_rate_hz` each, the camera at a reduced size,
and the gRPC server keeps a small buffer for a late page. The full-history mode (`live = false`, or whenever
the viewer writes a recording or logs into another server) keeps every picture on the timeline at the
per-entity rates below (about 1.4 MB/s: camera 4 Hz x 230 kB, four 151 x 180 pictures at 2 Hz, the rest
small), for scrubbing back.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from deixis_runtime import ServiceConfig


@dataclass(frozen=True)
class ViewerConfig(ServiceConfig):
    serve: bool = field(default=True, metadata={"help": "serve the web viewer (gRPC + page) from a child process"})
    grpc_port: int = field(default=9876, metadata={"help": "Rerun gRPC port (the data)"})
    bind_ip: str = field(default="127.0.0.1", metadata={
        "help": "address the gRPC data port and the page bind (0.0.0.0: every interface, as in a container)"})
    web_port: int = field(default=9090, metadata={"help": "web viewer port (the page)"})
    memory_limit: str | None = field(default=None, metadata={
        "help": "gRPC server's buffer for late viewers (oldest dropped first; bounds the server child's memory); "
                "default 2MiB live (what a page that connects late must ingest first), 16MiB with the full "
                "history (about the last 12 s at its rates)"})
    connect_url: str | None = field(default=None, metadata={"help": "log into this Rerun server instead"})
    save_path: str | None = field(default=None, metadata={"help": "also write an .rrd file here"})
    recording_id: str | None = field(default=None, metadata={"help": "shared recording id (default: random)"})
    camera_rate_hz: float = field(default=4.0, metadata={"help": "camera images per second of sim time"})
    features_rate_hz: float = field(default=5.0, metadata={"help": "edge and flow glyphs per second of sim time"})
    now_rate_hz: float = field(default=5.0, metadata={"help": "'fields now' plots per second of sim time"})
    spacetime_rate_hz: float = field(default=2.0, metadata={
        "help": "redraws of each space x time picture per second of sim time"})
    scalars_rate_hz: float = field(default=10.0, metadata={
        "help": "nodes, angles, eye state and truth samples per second of sim time"})
    history_rows: int = field(default=180, metadata={
        "help": "rows (activation snapshots) of each space x time picture: 180 at 30 fps is 6 s, 3 trials"})
    jpeg: bool = field(default=False, metadata={
        "help": "send images as JPEG (a tenth of the data, but the web viewer decodes them asynchronously and, "
                "under a steady stream of new ones on a loaded machine, shows its loading dots instead: seen in "
                "the live mode's soaks too, so it is off there as well)"})
    live_camera_scale: int = field(default=2, metadata={
        "help": "live mode: the camera image at 1/N of its size each way, raw pixels the page scales back (N = 2: "
                "a quarter of the data; an 800x500 page shows the image ~230 px wide anyway)"})
    jpeg_quality: int = field(default=80, metadata={"help": "JPEG quality of the camera images (with jpeg)"})
    flush_tick_s: float = field(default=1.0, metadata={
        "help": "Rerun's batcher flush period: the web page ingests chunks only while it draws a frame (~10 ms "
                "each), so fewer, larger chunks keep a slow page nearer real time (the SDK's default: 0.2 s)"})
    live: bool = field(default=True, metadata={
        "help": "a page that keeps up, showing now: the newest picture of each panel only (static, at most "
                "live_rate_hz, the camera at 1/live_camera_scale), the series no panel shows (gaze, truth) not "
                "sent, a small server buffer, and the camera image carries the wall clock it was sent at and the "
                "model time (bottom left), so the page shows how far behind it is; false: the full history on "
                "the timeline (a recording or another server always gets it)"})
    live_rate_hz: float = field(default=2.0, metadata={
        "help": "live mode: the most camera images, glyphs, 'fields now' lines and space x time pictures per "
                "second of sim time, each (a software-GL page draws 2-3 frames/s at 800x500: more is not seen)"})
    live_spacetime_rate_hz: float = field(default=0.5, metadata={
        "help": "live mode: redraws of each space x time picture per second of sim time (the biggest pictures, "
                "4 x 82 kB: at 2 Hz they were 7/8 of the live page's data; at 0.5 a redraw moves a 6-s picture 2 s)"})
    clock_stripe: bool = field(default=False, metadata={
        "help": "paint the wall clock into the camera image's top rows (to measure the browser's lag)"})

    def __post_init__(self) -> None:
        super().__post_init__()
        for name in ("grpc_port", "web_port"):
            if not 0 < getattr(self, name) < 65536:
                raise ValueError(f"{name} must be a TCP port, got {getattr(self, name)}")
        for name in ("camera_rate_hz", "features_rate_hz", "now_rate_hz", "spacetime_rate_hz", "scalars_rate_hz",
                     "flush_tick_s", "live_rate_hz", "live_spacetime_rate_hz"):
            if getattr(self, name) <= 0:
                raise ValueError(f"{name} must be > 0")
        if self.history_rows < 1:
            raise ValueError("history_rows must be >= 1")
        if self.live_camera_scale < 1:
            raise ValueError("live_camera_scale must be >= 1")
        if not 1 <= self.jpeg_quality <= 100:
            raise ValueError("jpeg_quality must be in 1..100")

    def server_memory_limit(self) -> str:
        """The gRPC server's buffer: as set, else small for a live page (a late page ingests all of it first)."""
        if self.memory_limit is not None:
            return self.memory_limit
        return "2MiB" if self.live else "16MiB"
