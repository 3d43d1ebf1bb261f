"""MCAP container: ROS 2 (CDR, ``ros2msg`` schemas, what Foxglove opens) and ROS 1-in-MCAP.

Reading needs the summary section (a truncated recording has none: ``mcap recover`` fixes
it). Each topic is streamed through its own reader, which seeks chunk by chunk.
"""

from __future__ import annotations

import os
from collections.abc import Iterator
from pathlib import Path

from hybrid_vio.errors import InputError
from hybrid_vio.io.ros_msgs import normalize_type

_ENCODINGS = {"cdr": 2, "ros1": 1}


class McapSource:
    def __init__(self, path: str | Path) -> None:
        from mcap.reader import make_reader

        self.path = Path(path)
        if not self.path.is_file():
            raise InputError(f"{self.path}: MCAP file not found")
        try:
            with self.path.open("rb") as f:
                reader = make_reader(f)
                summary = reader.get_summary()
                if summary is None:
                    raise InputError(f"{self.path}: MCAP has no summary section (truncated recording?); repair it with `mcap recover`")
                self.metadata = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
        except InputError:
            raise
        except Exception as exc:  # mcap raises its own EndOfFile, InvalidMagic, struct.error ...
            raise InputError(f"{self.path}: not a readable MCAP file, truncated or corrupt ({type(exc).__name__}: {exc})") from None
        self.topics: dict[str, str] = {}
        self._version: dict[str, int] = {}
        counts = summary.statistics.channel_message_counts if summary.statistics else {}
        self.counts: dict[str, int] = {}
        for cid, ch in summary.channels.items():
            schema = summary.schemas.get(ch.schema_id)
            if ch.message_encoding not in _ENCODINGS or schema is None:
                continue  # JSON, protobuf ... channels are not sensor streams we read
            self.topics[ch.topic] = normalize_type(schema.name)
            self._version[ch.topic] = _ENCODINGS[ch.message_encoding]
            self.counts[ch.topic] = self.counts.get(ch.topic, 0) + counts.get(cid, 0)

    def ros_version(self, topic: str) -> int:
        return self._version[topic]

    def iter_raw(self, topic: str) -> Iterator[bytes]:
        from mcap.reader import make_reader

        try:
            with self.path.open("rb") as f:
                # log_time_order=True reads a chunk only when its turn comes; insert order
                # (False) queues every chunk's messages before yielding one: the whole file.
                for _, _, message in make_reader(f).iter_messages(topics=[topic], log_time_order=True):
                    yield message.data
        except InputError:
            raise
        except Exception as exc:
            raise InputError(f"{self.path}: topic {topic}: MCAP is truncated or corrupt ({type(exc).__name__}: {exc})") from None


class McapWriter:
    """Writes MCAP (ROS 2 CDR by default, ``ros_version=1`` for ROS 1-in-MCAP) to a temporary
    name, renamed on close; abort leaves nothing."""

    has_metadata = True

    def __init__(
        self, path: str | Path, ros_version: int = 2, overwrite: bool = False, compression: str = "zstd", chunk_size: int = 4 << 20
    ) -> None:
        from mcap.writer import CompressionType, Writer

        from hybrid_vio.io.ros_msgs import Codec

        self.path = Path(path)
        if self.path.exists() and not overwrite:
            raise InputError(f"{self.path}: output exists (pass overwrite)")
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.ros_version = ros_version
        self.codec = Codec(ros_version)
        self.tmp = self.path.with_name(f".{self.path.name}.tmp-{os.getpid()}")
        self._f = self.tmp.open("wb")
        comp = {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4, "none": CompressionType.NONE}[compression]
        self._w = Writer(self._f, chunk_size=chunk_size, compression=comp)
        self._w.start(profile="ros2" if ros_version == 2 else "ros1", library="hybrid_vio")
        self._schemas: dict[str, int] = {}
        self._channels: dict[str, int] = {}
        self._seq: dict[str, int] = {}

    def write_raw(self, topic: str, msgtype: str, data: bytes, t_ns: int) -> None:
        cid = self._channels.get(topic)
        if cid is None:
            sid = self._schemas.get(msgtype)
            if sid is None:
                sid = self._schemas[msgtype] = self._w.register_schema(
                    name=self.codec.schema_name(msgtype),
                    encoding="ros2msg" if self.ros_version == 2 else "ros1msg",
                    data=self.codec.msgdef(msgtype).encode(),
                )
            cid = self._channels[topic] = self._w.register_channel(
                topic=topic, message_encoding="cdr" if self.ros_version == 2 else "ros1", schema_id=sid
            )
        seq = self._seq[topic] = self._seq.get(topic, -1) + 1
        self._w.add_message(cid, log_time=int(t_ns), data=data, publish_time=int(t_ns), sequence=seq)

    def add_metadata(self, name: str, data: dict[str, str]) -> None:
        self._w.add_metadata(name, data)

    def close(self) -> None:
        self._w.finish()
        self._f.close()
        os.replace(self.tmp, self.path)

    def abort(self) -> None:
        self._f.close()
        self.tmp.unlink(missing_ok=True)


def open_container(path: str | Path):
    """Bag1Source or McapSource by the file's magic bytes."""
    path = Path(path)
    try:
        with path.open("rb") as f:
            magic = f.read(13)
    except OSError as exc:
        raise InputError(f"{path}: cannot open ({exc.strerror})") from None
    if magic.startswith(b"\x89MCAP0\r\n"):
        return McapSource(path)
    if magic.startswith(b"#ROSBAG V2.0"):
        from hybrid_vio.io.rosbag1_io import Bag1Source

        return Bag1Source(path)
    if magic.startswith(b"SQLite format"):
        raise InputError(f"{path}: a ROS 2 SQLite bag; convert it to MCAP (`ros2 bag convert`) first")
    raise InputError(f"{path}: neither a ROS 1 bag nor an MCAP file (starts with {magic[:8]!r})")
