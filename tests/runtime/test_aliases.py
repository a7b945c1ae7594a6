"""The keys renamed to what they carry keep their old names for one release (proto/README.md's table).

A user's own service that still publishes an old key reaches our subscribers (plain, newest-only and ordered),
with one deprecation warning line naming the new key; the topic's own publisher on the new key still wins over
it; the bus tools map an old key to the new one; a recording made before the rename replays under the new keys.
"""

from __future__ import annotations

import logging
import re
from pathlib import Path

import pytest

from deixis_proto import (
    ACK,
    ALIASES,
    CAMERA,
    OBJECTS,
    SACCADE,
    TOPICS,
    CameraFrame,
    Objects,
    SaccadeCommand,
    Stamp,
    StepAck,
    current_key,
    encode,
)
from deixis_runtime.bustools import bag
from deixis_runtime.bustools.join import key_expr
from deixis_runtime.testing import loopback, wait_for


def frame(seq: int) -> CameraFrame:
    return CameraFrame(stamp=Stamp(seq, seq / 30), width=4, height=2, encoding="rgb8", data=bytes(24))


def warnings_naming(caplog: pytest.LogCaptureFixture, new_key: str) -> list[str]:
    return [r.getMessage() for r in caplog.records if r.levelno == logging.WARNING and "deprecated" in
            r.getMessage() and new_key in r.getMessage()]


@pytest.mark.unit
def test_every_old_key_names_a_topic_and_maps_to_it():
    assert len(ALIASES) == 7
    for old, new in ALIASES.items():
        assert TOPICS[new].alias == old and old not in TOPICS
        assert current_key(old) == new and current_key(f"deixis/{old}") == f"deixis/{new}"
        assert current_key(f"lab/a/{old}") == f"lab/a/{new}"  # under any prefix
    assert current_key("deixis/features/edges") == "deixis/features/edges"  # a key that kept its name
    assert current_key("deixis/fields/activation") == "deixis/fields/activation"


@pytest.mark.unit
def test_proto_readme_s_table_of_renamed_keys_is_the_aliases():
    text = (Path(__file__).resolve().parents[2] / "proto" / "README.md").read_text()
    table = text.split("### Renamed keys", 1)[1]
    rows = dict(re.findall(r"^\| `deixis/([^`]+)` \| `deixis/([^`]+)` \|$", table, re.MULTILINE))
    assert rows == ALIASES


@pytest.mark.contract
def test_an_old_key_reaches_a_subscriber_with_one_warning(caplog):
    caplog.set_level(logging.WARNING, logger="deixis.bus")
    with loopback() as net:
        legacy, ours = net.bus("legacy"), net.bus("fields")
        got: list[Objects] = []
        ours.subscribe(OBJECTS, got.append)
        old = f"deixis/{OBJECTS.alias}"
        # a plain client on the old key (no source token, nothing of ours), until the subscriber is matched
        wait_for(lambda: legacy.session.put(old, encode(Objects(stamp=Stamp(0, 0.0), objects=[]))) or got, 5,
                 interval_s=0.2, what=f"a message on {old}")
        for seq in (1, 2):
            legacy.session.put(old, encode(Objects(stamp=Stamp(seq, seq / 30), objects=[])))
        wait_for(lambda: [m.stamp.seq for m in got][-2:] == [1, 2], 5, what="both later messages, in order")
        assert ours.counters.get(old, "in") >= 3
        assert len(warnings_naming(caplog, OBJECTS.key())) == 1


@pytest.mark.contract
def test_a_newest_only_mailbox_reads_the_old_key_too(caplog):
    caplog.set_level(logging.WARNING, logger="deixis.bus")
    with loopback() as net:
        legacy, ours = net.bus("legacy"), net.bus("perception")
        box = ours.mailbox(CAMERA)
        old = CAMERA.alias_key()
        got = wait_for(lambda: legacy.session.put(old, encode(frame(4))) or box.get(0.2), 5,
                       what=f"a frame on {old}")
        assert got.stamp.seq == 4
        assert warnings_naming(caplog, CAMERA.key())


@pytest.mark.contract
def test_the_ordered_subscriber_reads_the_old_keys_in_order():
    """robot_sim's saccade-then-ack order holds for a user's fields that still publishes `fields/*`."""
    with loopback() as net:
        legacy, ours = net.bus("legacy"), net.bus("robot_sim")
        got: list = []
        ours.subscribe_ordered((SACCADE, ACK), got.append)
        probe = wait_for(lambda: legacy.session.put(ACK.alias_key(), encode(
            StepAck(stamp=Stamp(0, 0.0), service="fields", model_step=0))) or got, 5, interval_s=0.2,
            what="the first ack on the old key")
        assert probe
        for n in range(1, 21):
            legacy.session.put(SACCADE.alias_key(), encode(SaccadeCommand(stamp=Stamp(n, n / 30), angle_rad=-1.0,
                                                                           onset_step=n)))
            legacy.session.put(ACK.alias_key(), encode(StepAck(stamp=Stamp(n, n / 30), service="fields",
                                                               model_step=n)))
        wait_for(lambda: sum(m.stamp.seq > 0 for m in got) >= 40, 5, what="every message on the old keys")
        assert [(type(m).__name__, m.stamp.seq) for m in got if m.stamp.seq > 0] == \
            [(kind, n) for n in range(1, 21) for kind in ("SaccadeCommand", "StepAck")]


@pytest.mark.contract
def test_the_topics_own_publisher_on_the_new_key_wins_over_the_old_key():
    """One publisher is followed per topic over both keys: while perception publishes `objects`, a plain
    client's messages on `perception/objects` are counted foreign, not handed over."""
    with loopback() as net:
        perception, legacy, ours = net.bus("perception"), net.bus("legacy"), net.bus("fields")
        got: list[Objects] = []
        ours.subscribe(OBJECTS, got.append)
        pub = perception.publisher(OBJECTS)
        wait_for(lambda: pub.matched, 5, what="subscriber match")
        wait_for(lambda: pub.put(Objects(stamp=Stamp(0, 0.0), objects=[])) or got, 5, interval_s=0.2,
                 what="perception's first message")
        old = OBJECTS.alias_key()
        wait_for(lambda: legacy.session.put(old, encode(Objects(stamp=Stamp(99, 3.3), objects=[])))
                 or ours.counters.get(old, "foreign"), 5, interval_s=0.2, what="the old key's message, foreign")
        assert all(m.stamp.seq != 99 for m in got)


@pytest.mark.unit
def test_the_bus_tools_map_an_old_key_with_one_line(capsys):
    assert key_expr("deixis", "robot_sim/gaze") == "deixis/eyes/state"
    assert key_expr("deixis", "deixis/fields/saccade") == "deixis/attention/saccade"
    assert capsys.readouterr().err.splitlines() == [
        "deixis: deixis/robot_sim/gaze is deprecated, now deixis/eyes/state",
        "deixis: deixis/fields/saccade is deprecated, now deixis/attention/saccade",
    ]
    assert key_expr("deixis", "features/**") == "deixis/features/**" and not capsys.readouterr().err


@pytest.mark.unit
def test_a_recording_made_before_the_rename_reads_under_the_new_keys(tmp_path: Path):
    writer = bag.BagWriter(tmp_path)
    writer.add("deixis/robot_sim/camera/left", "application/msgpack;deixis.CameraFrame/v3", encode(frame(0)))
    writer.add("deixis/features/edges", "application/msgpack;deixis.EdgeFeatures/v3", b"")
    writer.close()
    assert [m.key for m in bag.read(tmp_path)] == ["deixis/camera/left", "deixis/features/edges"]
    # a filter by either name finds it
    assert [m.key for m in bag.read(tmp_path, ["camera/left"])] == ["deixis/camera/left"]
    assert [m.key for m in bag.read(tmp_path, ["robot_sim/camera/left"])] == ["deixis/camera/left"]
