"""The record format: one MCAP file (https://mcap.dev), the container ROS 2 bags and Foxglove read.

Why MCAP: it is an open, documented, indexed format with a well-kept Python package (`mcap`), and tools outside
this project open it. Layout of `DIR/bus.mcap`:
- one channel per key (`topic` = the full Zenoh key, e.g. `deixis/camera/left`), message encoding
  `msgpack`, channel metadata `zenoh_encoding` (e.g. `application/msgpack;deixis.CameraFrame/v3`);
- the channel's schema: the message type's JSON Schema from proto/schema.json (encoding `jsonschema`), or none
  for keys outside the contract;
- each message: the exact payload bytes as they were on the bus, `log_time` = when the recorder received it
  (ns since the epoch), `publish_time` = the Zenoh timestamp when the router stamped it, else the log time;
- the header's profile is `deixis`, library `deixis record`.
A recording made while keys were named after their producer reads under the new names (proto's `current_key`),
so it replays into today's stages.
"""

from __future__ import annotations

import json
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import BinaryIO

from mcap.reader import make_reader
from mcap.writer import Writer

from deixis_proto import current_key
from deixis_proto.schema import schema

from .decoding import message_type

FILE = "bus.mcap"


@dataclass(frozen=True)
class Recorded:
    key: str
    encoding: str
    payload: bytes
    log_time_ns: int


class BagWriter:
    """Appends samples to DIR/bus.mcap; one channel per key, created on first sight. Not thread-safe: callers lock."""

    def __init__(self, folder: Path, prefix: str = "deixis") -> None:
        folder.mkdir(parents=True, exist_ok=True)
        self.path = folder / FILE
        self._f: BinaryIO = self.path.open("wb")
        self._w = Writer(self._f)
        self._w.start(profile="deixis", library="deixis record")
        self._channels: dict[str, int] = {}
        self._schemas: dict[str, int] = {}
        self._defs = schema().get("$defs", {})
        self.prefix = prefix
        self.count = 0

    def _channel(self, key: str, encoding: str) -> int:
        if key in self._channels:
            return self._channels[key]
        cls = message_type(encoding, key, self.prefix)
        schema_id = 0
        if cls is not None and cls.__name__ in self._defs:
            name = cls.__name__
            if name not in self._schemas:
                body = {"$ref": f"#/$defs/{name}", "$defs": self._defs}
                self._schemas[name] = self._w.register_schema(name=name, encoding="jsonschema",
                                                              data=json.dumps(body).encode())
            schema_id = self._schemas[name]
        cid = self._w.register_channel(topic=key, message_encoding="msgpack", schema_id=schema_id,
                                       metadata={"zenoh_encoding": encoding})
        self._channels[key] = cid
        return cid

    def add(self, key: str, encoding: str, payload: bytes, log_time_ns: int | None = None,
            publish_time_ns: int | None = None) -> None:
        t = log_time_ns if log_time_ns is not None else time.time_ns()
        cid = self._channel(key, encoding)
        self._w.add_message(channel_id=cid, log_time=t, publish_time=publish_time_ns or t, data=payload,
                            sequence=self.count)
        self.count += 1

    def close(self) -> None:
        self._w.finish()
        self._f.close()


def bag_path(where: Path) -> Path:
    """DIR or DIR/bus.mcap or any .mcap file."""
    return where / FILE if where.is_dir() else where


def read(where: Path, keys: list[str] | None = None) -> Iterator[Recorded]:
    """The recorded messages in log-time order (optionally only keys matching one of `keys` by suffix), each
    deprecated key under its new name."""
    wanted = [current_key(k) for k in keys or ()]
    with bag_path(where).open("rb") as f:
        for _schema, channel, message in make_reader(f).iter_messages(log_time_order=True):
            topic = current_key(channel.topic)
            if wanted and not any(topic == k or topic.endswith("/" + k) for k in wanted):
                continue
            yield Recorded(topic, channel.metadata.get("zenoh_encoding", ""), bytes(message.data),
                           message.log_time)
