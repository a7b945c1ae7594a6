"""Every list, map and name of the contract has a largest size, refused on decode (before anything is built)."""

from __future__ import annotations

import math

import msgspec
import pytest

import deixis_proto as p
from deixis_proto.messages import MAX_ELEMENTS, MAX_NAME, MAX_OBJECTS, MAX_SAMPLES
from deixis_proto.params import MAX_PARAMS

STAMP = {"seq": 0, "sim_time_s": 0.0}
BALL = {"name": "ball", "angle_rad": -2.0, "px": [1.0, 2.0], "area_px": 3.0}


def _decode(cls, raw):
    return p.decode(msgspec.msgpack.encode({"v": cls.VERSION, **raw}), cls, "k")


def test_an_objects_list_of_100000_entries_is_refused():
    with pytest.raises(p.DecodeError, match=rf"Expected `array` of length <= {MAX_OBJECTS}"):
        _decode(p.Objects, {"stamp": STAMP, "objects": [BALL] * 100_000})
    assert len(_decode(p.Objects, {"stamp": STAMP, "objects": [BALL] * MAX_OBJECTS}).objects) == MAX_OBJECTS


def test_a_field_activation_is_bounded_in_fields_nodes_and_samples():
    def act(n_fields=4, samples=301, n_nodes=3):
        return {"stamp": STAMP, "step": 0, "x_min_rad": -math.pi, "x_max_rad": 0.0, "samples": samples,
                "fields": {f"f{i}": [0.0] * samples for i in range(n_fields)},
                "nodes": {f"n{i}": 0.0 for i in range(n_nodes)}}

    _decode(p.FieldActivation, act())
    _decode(p.FieldActivation, act(MAX_ELEMENTS, 16, MAX_ELEMENTS))
    for bad in (act(MAX_ELEMENTS + 1, 16), act(1, MAX_SAMPLES + 1), act(1, 16, MAX_ELEMENTS + 1)):
        with pytest.raises(p.DecodeError):
            _decode(p.FieldActivation, bad)


def test_names_are_bounded():
    with pytest.raises(p.DecodeError, match=rf"length <= {MAX_NAME}"):
        _decode(p.Objects, {"stamp": STAMP, "objects": [{**BALL, "name": "x" * (MAX_NAME + 1)}]})
    with pytest.raises(p.DecodeError, match=rf"length <= {MAX_NAME}"):
        _decode(p.StepAck, {"stamp": STAMP, "service": "x" * 10_000})


def test_a_params_request_is_bounded():
    with pytest.raises(p.DecodeError):
        _decode(p.ParamsRequest, {"set": {f"k{i}": 1 for i in range(MAX_PARAMS + 1)}})
    assert _decode(p.ParamsRequest, {"set": {"c_pa": 3.0}}).set == {"c_pa": 3.0}


def test_built_in_python_the_same_bounds_hold():
    """A stage that builds a message (no decode) is held to the same sizes by its check."""
    with pytest.raises(ValueError, match=f"objects must have at most {MAX_OBJECTS} entries"):
        p.Objects(stamp=p.Stamp(0, 0.0), objects=[p.DetectedObject("b", -2.0, (1.0, 2.0), 3.0)] * (MAX_OBJECTS + 1))
