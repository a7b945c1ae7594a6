"""The gesture_nets service: edge + flow features of each frame in, one PointingEstimate per frame out.

A thin shell over `Pointer`: the two feature halves of a frame are paired by `stamp.seq` (see `pairing`), the
networks run in the service's own thread, never on a Zenoh callback thread, and every frame that had edges gets
exactly one answer stamped with that frame, "no gesture" included. Flow `valid=False` (first frame, a gap)
means no flow estimate for that frame, never a pretend stillness.
"""

from __future__ import annotations

import queue
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from deixis_proto import EDGES, FLOW, POINTING, EdgeFeatures, FlowFeatures, PointingEstimate, params_key
from deixis_runtime import Service, ServiceConfig

from .pairing import Pair, Pairer
from .pointer import Pointer, Thresholds


@dataclass(frozen=True)
class GestureNetsConfig(ServiceConfig):
    """Where the weights are, how long to wait for a frame's flow, optional threshold overrides."""

    weights_dir: str = field(default="", metadata={"help": "folder with edge.pt, flow.pt, pointer.json ('' = shipped)"})
    pair_wait_s: float = field(default=0.5, metadata={"help": "answer a frame from its edges alone after this"})
    edge_min_strength: float | None = field(
        default=None, metadata={"help": "edge strength that counts as pointing (None = the shipped calibration)"}
    )
    flow_min_strength: float | None = field(
        default=None, metadata={"help": "flow strength that counts as pointing (None = the shipped calibration)"}
    )

    def __post_init__(self) -> None:
        super().__post_init__()
        if not self.pair_wait_s > 0:
            raise ValueError(f"pair_wait_s must be > 0, got {self.pair_wait_s}")
        for name in ("edge_min_strength", "flow_min_strength"):
            value = getattr(self, name)
            if value is not None and not (np.isfinite(value) and value >= 0):
                raise ValueError(f"{name} must be >= 0, got {value}")


class GestureNetsService(Service):
    """Reads the pointed direction from each frame's features with the edge-NN and the flow-NN."""

    name = "gesture_nets"
    config_cls = GestureNetsConfig

    def setup(self) -> None:
        cfg: GestureNetsConfig = self.config  # type: ignore[assignment]
        self.pointer = Pointer.load(cfg.weights_dir or None)
        shipped = self.pointer.thresholds
        self.pointer.thresholds = Thresholds(
            edge_min_strength=shipped.edge_min_strength if cfg.edge_min_strength is None else cfg.edge_min_strength,
            flow_min_strength=shipped.flow_min_strength if cfg.flow_min_strength is None else cfg.flow_min_strength,
        )
        self.pairer = Pairer(max_wait_s=cfg.pair_wait_s)
        self.ready: queue.Queue[Pair] = queue.Queue()
        self.answered = 0
        self.out = self.bus.publisher(POINTING)
        self.bus.subscribe(EDGES, self.on_edges)
        self.bus.subscribe(FLOW, self.on_flow)
        self.bus.queryable(params_key(self.name, self.bus.prefix), self.on_params)
        self.log.info("weights %s, thresholds %s", cfg.weights_dir or "shipped", self.pointer.thresholds)

    def on_edges(self, msg: EdgeFeatures) -> None:
        for pair in self.pairer.add_edges(msg.stamp.seq, msg, time.monotonic()):
            self.ready.put(pair)

    def on_flow(self, msg: FlowFeatures) -> None:
        for pair in self.pairer.add_flow(msg.stamp.seq, msg, time.monotonic()):
            self.ready.put(pair)

    def on_params(self, request: dict[str, Any]) -> dict[str, Any]:
        """Read the thresholds; a request naming one sets it (a finite number >= 0)."""
        t = self.pointer.thresholds
        values = {"edge_min_strength": t.edge_min_strength, "flow_min_strength": t.flow_min_strength}
        for key, value in request.items():
            if key not in values:
                raise ValueError(f"unknown parameter {key!r}; known: {sorted(values)}")
            if isinstance(value, bool) or not isinstance(value, int | float) or not np.isfinite(value) or value < 0:
                raise ValueError(f"{key} must be a finite number >= 0, got {value!r}")
            values[key] = float(value)
        self.pointer.thresholds = Thresholds(**values)
        return {**values, "answered": self.answered, "edges_only": self.pairer.edges_only}

    def info(self) -> dict[str, Any]:
        """`deixis status`: frames answered, answered without flow, halves dropped, the thresholds."""
        t = self.pointer.thresholds
        return {**super().info(), "answered": self.answered, "edges_only": self.pairer.edges_only,
                "unpaired_flow": self.pairer.unpaired_flow, "edge_min_strength": t.edge_min_strength,
                "flow_min_strength": t.flow_min_strength}

    def run(self) -> None:
        while not self.stopping.is_set():
            try:
                pair = self.ready.get(timeout=0.05)
            except queue.Empty:
                for late in self.pairer.expire(time.monotonic()):
                    self.ready.put(late)
                continue
            try:
                self.out.put(self.answer(pair))
                self.answered += 1
            except Exception:
                self.log.exception("frame %d: could not answer", pair.seq)

    def answer(self, pair: Pair) -> PointingEstimate:
        edges = np.asarray(pair.edges.values, dtype=np.float32)
        flow = None
        if pair.flow is not None and pair.flow.valid:
            flow = np.asarray(pair.flow.values, dtype=np.float32)
        est = self.pointer.estimate(edges, flow)
        return PointingEstimate(stamp=pair.edges.stamp, **est)
