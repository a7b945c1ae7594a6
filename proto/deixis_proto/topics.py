"""Every key expression of deixis, once, under a configurable prefix (default `deixis`).

A `Topic` binds a key suffix to its message type and says whether a slow consumer may skip to the newest
sample (frames) or must see every one (saccades, acks). Keys are named by what they carry, not by who sends it:
the camera service publishes `camera/left` as robot_sim does, and a stage that reads it knows nothing of either.

`alias` is the key a topic had while keys were named after their producer (`robot_sim/camera/left`). For one
release the runtime's subscribers read it as well (with one deprecation warning line naming the new key), the
bus tools map it to the new key, and the secured profile's ACL admits both; publishers publish only the new key.
`ALIASES` maps old suffix -> new; `current_key` is that mapping for a user's key or a recorded one.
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
    alias: str = ""  # the deprecated key suffix that is still read (module docstring); "" when none

    def key(self, prefix: str = DEFAULT_PREFIX) -> str:
        return f"{prefix}/{self.suffix}"

    def alias_key(self, prefix: str = DEFAULT_PREFIX) -> str:
        """The deprecated key still read for one release, or "" when the topic has none."""
        return f"{prefix}/{self.alias}" if self.alias else ""


CAMERA = Topic("camera/left", CameraFrame, "robot_sim", True, "camera frames of the left eye",
               alias="robot_sim/camera/left")
GAZE = Topic("eyes/state", EyeState, "robot_sim", True, "eye state, once per frame", alias="robot_sim/gaze")
TRUTH = Topic("scene/truth", SceneTruth, "robot_sim", False, "scene ground truth, once per frame",
              alias="robot_sim/truth")
OBJECTS = Topic("objects", Objects, "perception", False, "objects found by colour, once per frame",
                alias="perception/objects")
EDGES = Topic("features/edges", EdgeFeatures, "features", False, "196 edge features, once per frame")
FLOW = Topic(
    "features/flow", FlowFeatures, "features", False, "392 flow features or 'no flow', once per frame"
)
POINTING = Topic("pointing", PointingEstimate, "gesture_nets", False, "two pointed angles per frame",
                 alias="gesture_nets/pointing")
ACTIVATION = Topic("fields/activation", FieldActivation, "fields", True, "decimated field activations")
# Saccade and ack share their first chunk so that robot_sim reads both through one ordered subscriber on
# `attention/*` (a saccade before the ack that follows it): a Zenoh key expression has no alternation.
SACCADE = Topic("attention/saccade", SaccadeCommand, "fields", False, "saccade command to the eyes",
                alias="fields/saccade")
ACK = Topic("attention/ack", StepAck, "fields", False, "lock-step: model time reached for a frame",
            alias="fields/ack")

TOPICS: dict[str, Topic[Any]] = {
    t.suffix: t for t in (CAMERA, GAZE, TRUTH, OBJECTS, EDGES, FLOW, POINTING, ACTIVATION, SACCADE, ACK)
}

# old key suffix -> new, for one release (proto/README.md's table)
ALIASES: dict[str, str] = {t.alias: t.suffix for t in TOPICS.values() if t.alias}


def current_key(key: str) -> str:
    """A key or key suffix with a deprecated topic name mapped to its new one (`deixis/robot_sim/gaze` ->
    `deixis/eyes/state`, `fields/ack` -> `attention/ack`), anything else as it is: what the bus tools and a
    recording made before the rename go by."""
    for old, new in ALIASES.items():
        if key == old or key.endswith("/" + old):
            return key[: len(key) - len(old)] + new
    return key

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
