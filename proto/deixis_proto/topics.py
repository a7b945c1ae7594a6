"""Every key expression of deixis, once, under a configurable prefix (default `deixis`).

A `Topic` binds a key suffix to its message type and says whether a slow consumer may skip to the newest
sample (frames) or must see every one (saccades, acks).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Generic, TypeVar

from .base import Message
from .messages import (
    CameraFrame,
    EdgeFeatures,
    EyeState,
    FieldActivation,
    FlowFeatures,
    Objects,
    PointingEstimate,
    SaccadeCommand,
    SceneTruth,
    StepAck,
)

DEFAULT_PREFIX = "deixis"

M = TypeVar("M", bound=Message)


@dataclass(frozen=True)
class Topic(Generic[M]):
    """A key suffix, its message type, its publisher and its delivery rule."""

    suffix: str
    type: type[M]
    publisher: str
    latest_only: bool = False
    doc: str = ""

    def key(self, prefix: str = DEFAULT_PREFIX) -> str:
        return f"{prefix}/{self.suffix}"


CAMERA = Topic("robot_sim/camera/left", CameraFrame, "robot_sim", True, "camera frames of the left eye")
GAZE = Topic("robot_sim/gaze", EyeState, "robot_sim", True, "eye state, once per frame")
TRUTH = Topic("robot_sim/truth", SceneTruth, "robot_sim", False, "scene ground truth, once per frame")
OBJECTS = Topic("perception/objects", Objects, "perception", False, "objects found by colour, once per frame")
EDGES = Topic("features/edges", EdgeFeatures, "features", False, "196 edge features, once per frame")
FLOW = Topic(
    "features/flow", FlowFeatures, "features", False, "392 flow features or 'no flow', once per frame"
)
POINTING = Topic(
    "gesture_nets/pointing", PointingEstimate, "gesture_nets", False, "two pointed angles per frame"
)
ACTIVATION = Topic("fields/activation", FieldActivation, "fields", True, "decimated field activations")
SACCADE = Topic("fields/saccade", SaccadeCommand, "fields", False, "saccade command to robot_sim")
ACK = Topic("fields/ack", StepAck, "fields", False, "lock-step: model time reached for a frame")

TOPICS: dict[str, Topic[Any]] = {
    t.suffix: t for t in (CAMERA, GAZE, TRUTH, OBJECTS, EDGES, FLOW, POINTING, ACTIVATION, SACCADE, ACK)
}

ALIVE = "alive"
READY = "ready"
INFO = "info"
PARAMS = "params"


def alive_key(service: str, prefix: str = DEFAULT_PREFIX) -> str:
    """Liveliness token of one running service."""
    return f"{prefix}/{ALIVE}/{service}"


def ready_key(service: str, prefix: str = DEFAULT_PREFIX) -> str:
    """Liveliness token a service holds once it answers, not merely runs: `alive` comes with the session, `ready`
    after its setup and warm-up (fields' compiled engine and first step, gesture_nets' first forward pass), which
    after a restart can be seconds later."""
    return f"{prefix}/{READY}/{service}"


def info_key(service: str, prefix: str = DEFAULT_PREFIX) -> str:
    """Queryable through which a running service says what it is (host, pid, since, counters) for `deixis status`."""
    return f"{prefix}/{INFO}/{service}"


def params_key(service: str, prefix: str = DEFAULT_PREFIX) -> str:
    """Queryable through which a service serves and takes its live parameters."""
    return f"{prefix}/{service}/{PARAMS}"
