"""One episode as a rosbag2 MCAP file (profile "ros2", ros2msg schemas, CDR payloads) from the
serialized messages the recorder receives: written as they come, never decoded.

Crash-safe: the file is written without chunks to ``<name>.mcap.part`` and flushed to disk
every ``flush_period`` seconds, so a `kill -9` loses at most that much; `recover` turns what
a crash left into a finished, indexed file (`ros2 bag info`, Foxglove and read_episode open
it), and close() renames the finished file into place atomically.
"""
from __future__ import annotations

import os
import time
from pathlib import Path

from mcap.records import Channel, Message, Metadata, Schema
from mcap.stream_reader import StreamReader
from mcap.writer import CompressionType, Writer

from sfp_ros.recording.msgdefs import message_definition

PART = ".part"
START_METADATA = "episode_start"  # written when recording starts: what recovery keeps


class BagWriter:
    """Streams messages of any registered type to ``path`` + .part; close() finishes it."""

    def __init__(self, path: str | Path, flush_period: float = 1.0) -> None:
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.part = self.path.with_name(self.path.name + PART)
        self._file = open(self.part, "wb")
        self._writer = Writer(self._file, use_chunking=False, compression=CompressionType.NONE)
        self._writer.start(profile="ros2", library="sfp_ros recorder")
        self._schemas: dict[str, int] = {}
        self._channels: dict[str, int] = {}
        self.flush_period = flush_period
        self._flushed = time.monotonic()
        self.bytes = 0
        self.messages = 0

    def start_metadata(self, metadata: dict[str, str]) -> None:
        """The episode's facts known at its start (task, operator, rates, cameras): a crash
        keeps them (recover); close() writes the final "episode" record."""
        self._writer.add_metadata(START_METADATA, {k: str(v) for k, v in metadata.items()})
        self.flush()

    def write(self, topic: str, datatype: str, cdr: bytes, log_ns: int,
              publish_ns: int | None = None) -> None:
        """One serialized message of ``datatype`` (rosbag2's name: pkg/msg/Type)."""
        if topic not in self._channels:
            if datatype not in self._schemas:
                self._schemas[datatype] = self._writer.register_schema(
                    datatype, "ros2msg", message_definition(datatype).encode())
            self._channels[topic] = self._writer.register_channel(
                topic, "cdr", self._schemas[datatype])
        self._writer.add_message(self._channels[topic], log_ns, bytes(cdr),
                                 publish_ns if publish_ns is not None else log_ns)
        self.bytes += len(cdr)
        self.messages += 1
        if time.monotonic() - self._flushed >= self.flush_period:
            self.flush()

    def flush(self) -> None:
        """What is written so far survives a crash of this process (and of the machine)."""
        self._file.flush()
        os.fsync(self._file.fileno())
        self._flushed = time.monotonic()

    def close(self, metadata: dict[str, str]) -> Path:
        """Finish (metadata "episode", summary, index), fsync, rename into place."""
        try:
            self._writer.add_metadata("episode", {k: str(v) for k, v in metadata.items()})
            self._writer.finish()
            self.flush()
            self._file.close()
            self.part.replace(self.path)
        except BaseException:
            self._file.close()
            raise
        return self.path

    def discard(self) -> None:
        """Drop this episode (the operator's choice): its .part file is removed."""
        self._file.close()
        self.part.unlink(missing_ok=True)


def recover(part: str | Path) -> Path:
    """A .part file a crash left -> a finished file beside it (``<name>.mcap``), with every
    complete message up to the crash and metadata recovered=true; the .part is removed."""
    part = Path(part)
    target = part.with_name(part.name[:-len(PART)]) if part.name.endswith(PART) else \
        part.with_suffix(".recovered.mcap")
    schemas: dict[int, Schema] = {}
    channels: dict[int, Channel] = {}
    messages: list[Message] = []
    metadata: dict[str, str] = {}
    with open(part, "rb") as handle:
        try:
            for record in StreamReader(handle, validate_crcs=False).records:
                if isinstance(record, Schema):
                    schemas[record.id] = record
                elif isinstance(record, Channel):
                    channels[record.id] = record
                elif isinstance(record, Message):
                    messages.append(record)
                elif isinstance(record, Metadata) and record.name in ("episode",
                                                                      START_METADATA):
                    metadata = {**metadata, **record.metadata}
        except Exception:  # noqa: BLE001 - the record the crash cut short, of any kind
            pass
    tmp = target.with_name(target.name + ".recovering")
    with open(tmp, "wb") as out:
        writer = Writer(out)
        writer.start(profile="ros2", library="sfp_ros recorder (recovered)")
        schema_ids = {sid: writer.register_schema(s.name, s.encoding, s.data)
                      for sid, s in schemas.items()}
        channel_ids = {cid: writer.register_channel(c.topic, c.message_encoding,
                                                    schema_ids[c.schema_id], c.metadata)
                       for cid, c in channels.items() if c.schema_id in schema_ids}
        for message in messages:
            if message.channel_id in channel_ids:
                writer.add_message(channel_ids[message.channel_id], message.log_time,
                                   message.data, message.publish_time, message.sequence)
        writer.add_metadata("episode", {**metadata, "recovered": "true"})
        writer.finish()
        out.flush()
        os.fsync(out.fileno())
    tmp.replace(target)
    part.unlink()
    return target
