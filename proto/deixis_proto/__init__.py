"""deixis' wire contract: message types, key expressions, msgpack codec. Depends on msgspec only."""

from .base import Message, Stamp
from .codec import DecodeError, decode, encode, encoding_of
from .messages import (
    EDGE_FEATURES,
    FLOW_FEATURES,
    GESTURE_PHASES,
    CameraFrame,
    DetectedObject,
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
from .topics import (
    ACK,
    ACTIVATION,
    CAMERA,
    DEFAULT_PREFIX,
    EDGES,
    FLOW,
    GAZE,
    OBJECTS,
    POINTING,
    SACCADE,
    TOPICS,
    TRUTH,
    Topic,
    alive_key,
    params_key,
)

__all__ = [
    "ACK", "ACTIVATION", "CAMERA", "DEFAULT_PREFIX", "EDGES", "EDGE_FEATURES", "FLOW", "FLOW_FEATURES", "GAZE",
    "GESTURE_PHASES", "OBJECTS", "POINTING", "SACCADE", "TOPICS", "TRUTH", "CameraFrame", "DecodeError",
    "DetectedObject", "EdgeFeatures", "EyeState", "FieldActivation", "FlowFeatures", "Message", "Objects",
    "PointingEstimate", "SaccadeCommand", "SceneTruth", "Stamp", "StepAck", "Topic", "alive_key", "decode",
    "encode", "encoding_of", "params_key",
]
