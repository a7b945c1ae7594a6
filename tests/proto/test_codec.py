"""Every message round-trips; every kind of malformed payload is rejected naming the key and the field."""

from __future__ import annotations

from pathlib import Path

import msgspec
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from message_strategies import MESSAGES

import deixis_proto as p
from deixis_proto.schema import render

ROOT = Path(__file__).resolve().parents[2]

def test_every_topic_type_has_a_strategy():
    assert {t.type for t in p.TOPICS.values()} == set(MESSAGES)


@pytest.mark.parametrize("cls", list(MESSAGES), ids=lambda c: c.__name__)
def test_round_trip(cls):
    @settings(max_examples=40, deadline=None)
    @given(MESSAGES[cls])
    def check(msg):
        back = p.decode(p.encode(msg), cls, "k")
        assert back == msg and back.v == cls.VERSION

    check()


def _edges(**over):
    d = {"v": p.EdgeFeatures.VERSION, "stamp": {"seq": 1, "sim_time_s": 0.5}, "values": [0.5] * 196}
    d.update(over)
    return msgspec.msgpack.encode(d)


BAD = {
    "not msgpack": (b"\xc1\xc1", "$"),
    "truncated": (p.encode(p.EdgeFeatures(stamp=p.Stamp(1, 0.0), values=[0.1] * 196))[:-5], "$"),
    "not a map": (msgspec.msgpack.encode([1, 2, 3]), "$"),
    "wrong type": (_edges(values="abc"), "$.values"),
    "wrong element type": (_edges(values=["x"] * 196), "$.values[0]"),
    "too short": (_edges(values=[0.1] * 195), "$.values"),
    "nan": (_edges(values=[float("nan")] + [0.1] * 195), "$.values[0]"),
    "inf stamp": (_edges(stamp={"seq": 1, "sim_time_s": float("inf")}), "$.stamp.sim_time_s"),
    "negative seq": (_edges(stamp={"seq": -1, "sim_time_s": 0.0}), "$.stamp.seq"),
    "missing field": (msgspec.msgpack.encode({"v": 3, "values": [0.1] * 196}), "$"),
    "missing version": (msgspec.msgpack.encode({"stamp": {"seq": 1, "sim_time_s": 0.5}, "values": [0.1] * 196}),
                        "$"),
    "unrepresentable sim time": (_edges(stamp={"seq": 1, "sim_time_s": 9.3e9}), "$.stamp.sim_time_s"),
    "negative trial": (_edges(stamp={"seq": 1, "sim_time_s": 0.0, "trial": -2}), "$.stamp.trial"),
    "future version": (_edges(v=99), "$.v"),
}


@pytest.mark.parametrize("case", list(BAD))
def test_malformed_rejected_naming_key_and_field(case):
    payload, field = BAD[case]
    with pytest.raises(p.DecodeError) as info:
        p.decode(payload, p.EdgeFeatures, "deixis/features/edges")
    e = info.value
    assert e.key == "deixis/features/edges" and e.type_name == "EdgeFeatures"
    assert e.field.startswith(field), (e.field, str(e))
    assert str(e).startswith("deixis/features/edges: bad EdgeFeatures payload: ")


def test_frame_size_must_match_encoding():
    with pytest.raises(ValueError, match="data must hold"):
        p.CameraFrame(stamp=p.Stamp(0, 0.0), width=4, height=4, encoding="rgb8", data=bytes(47))
    bad = msgspec.msgpack.encode({"v": 3, "stamp": {"seq": 0, "sim_time_s": 0.0}, "width": 4, "height": 4,
                                  "encoding": "yuv9", "data": bytes(48)})
    with pytest.raises(p.DecodeError, match="encoding"):
        p.decode(bad, p.CameraFrame, "cam")


@settings(max_examples=200, deadline=None)
@given(st.binary(max_size=64))
def test_random_bytes_never_crash_the_decoder(blob):
    for cls in MESSAGES:
        try:
            p.decode(blob, cls, "k")
        except p.DecodeError:
            pass


def test_keys_are_prefixed_and_unique():
    keys = [t.key("lab1") for t in p.TOPICS.values()]
    assert len(set(keys)) == len(keys) and all(k.startswith("lab1/") for k in keys)
    assert p.CAMERA.key() == "deixis/camera/left"
    assert p.alive_key("fields") == "deixis/alive/fields"


def test_schema_file_is_in_step_with_the_code():
    assert (ROOT / "proto" / "schema.json").read_text() == render(), (
        "proto/schema.json is stale: run `python -m deixis_proto.schema > proto/schema.json`"
    )


def test_proto_readme_names_every_key_and_type():
    text = (ROOT / "proto" / "README.md").read_text()
    for t in p.TOPICS.values():
        assert f"`deixis/{t.suffix}`" in text and t.type.__name__ in text
