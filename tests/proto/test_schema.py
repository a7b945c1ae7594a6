"""schema.json says exactly what the decoder enforces: on valid messages and on every kind of mutation of them."""

from __future__ import annotations

import math

import msgspec
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from message_strategies import MESSAGES
from schema_check import accepts

import deixis_proto as p

ODD = [float("nan"), float("inf"), -1, -1.5, 0, 2, 1.0, 1e12, -1e12, "x", "", None, True, [], {}, b"\x00",
       [0.5], math.pi + 1e-6]


def _paths(obj, prefix=()):
    """Every path into a decoded msgpack map: dict keys and list indices (the first few of a long list)."""
    yield prefix
    if isinstance(obj, dict):
        for k, v in obj.items():
            yield from _paths(v, (*prefix, k))
    elif isinstance(obj, list):
        for i, v in enumerate(obj[:3]):
            yield from _paths(v, (*prefix, i))


def _mutate(obj, path, value):
    if not path:
        return value
    head, *rest = path
    out = dict(obj) if isinstance(obj, dict) else list(obj)
    if value is _DROP and not rest:
        del out[head]
        return out
    out[head] = _mutate(obj[head], tuple(rest), value)
    return out


_DROP = object()


def _decoder_accepts(cls, raw) -> bool:
    try:
        p.decode(msgspec.msgpack.encode(raw), cls, "k")
    except p.DecodeError:
        return False
    return True


@pytest.mark.parametrize("cls", list(MESSAGES), ids=lambda c: c.__name__)
def test_schema_and_decoder_agree_on_valid_and_mutated_payloads(cls):
    @settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
    @given(MESSAGES[cls], st.data())
    def check(msg, data):
        raw = msgspec.msgpack.decode(p.encode(msg))
        assert accepts(cls.__name__, raw), raw
        paths = [q for q in _paths(raw) if q]
        for _ in range(6):
            path = data.draw(st.sampled_from(paths))
            value = data.draw(st.sampled_from([*ODD, _DROP]))
            bad = _mutate(raw, path, value)
            assert _decoder_accepts(cls, bad) == accepts(cls.__name__, bad), (path, value)

    check()


def test_the_version_is_required_and_a_frame_must_hold_its_bytes():
    frame = msgspec.msgpack.decode(p.encode(p.CameraFrame(stamp=p.Stamp(0, 0.0), width=2, height=1,
                                                          encoding="mono8", data=b"ab")))
    assert accepts("CameraFrame", frame)
    for bad in (_mutate(frame, ("v",), _DROP), _mutate(frame, ("data",), b"abc"), _mutate(frame, ("data",), "ab")):
        assert not accepts("CameraFrame", bad) and not _decoder_accepts(p.CameraFrame, bad)
