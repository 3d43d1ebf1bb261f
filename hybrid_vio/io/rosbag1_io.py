"""ROS 1 bag container (rosbags): topic listing, per-topic raw streams, atomic writer."""

from __future__ import annotations

import os
from collections.abc import Iterator
from pathlib import Path

from hybrid_vio.errors import InputError
from hybrid_vio.io.ros_msgs import normalize_type, typestore


def _reader_errors():
    """What rosbags raises on a damaged bag: ReaderError, and where its index or a chunk is
    corrupt also AssertionError, struct.error, zlib/lz4/bz2 errors, KeyError, ... (all seen
    fuzzing); the bag is the only input here, so any of them means a bad file."""
    return (Exception,)


class Bag1Source:
    """A ROS 1 bag read one topic at a time (each stream has its own file handle, so a
    time-ordered merge never buffers more than one message per topic)."""

    def __init__(self, path: str | Path) -> None:
        from rosbags.rosbag1 import Reader

        self.path = Path(path)
        if not self.path.is_file():
            raise InputError(f"{self.path}: bag file not found")
        try:
            with Reader(self.path) as r:
                self.topics = {c.topic: normalize_type(c.msgtype) for c in r.connections}
                self.counts = {}
                for c in r.connections:
                    self.counts[c.topic] = self.counts.get(c.topic, 0) + c.msgcount
        except _reader_errors() as exc:
            raise InputError(
                f"{self.path}: not a readable ROS 1 bag, truncated or not indexed ({type(exc).__name__}: {exc}); try `rosbag reindex`"
            ) from None
        self.metadata: dict[str, dict[str, str]] = {}

    def ros_version(self, topic: str) -> int:
        return 1

    def iter_raw(self, topic: str) -> Iterator[bytes]:
        from rosbags.rosbag1 import Reader

        try:
            with Reader(self.path) as r:
                conns = [c for c in r.connections if c.topic == topic]
                for _, _, raw in r.messages(connections=conns):
                    yield raw
        except _reader_errors() as exc:
            raise InputError(f"{self.path}: topic {topic}: bag is truncated or corrupt ({type(exc).__name__}: {exc})") from None


class Bag1Writer:
    """Writes a ROS 1 bag to a temporary name, renamed on close; abort leaves nothing."""

    ros_version = 1
    has_metadata = False  # the layout goes on the rig topic instead

    def __init__(self, path: str | Path, overwrite: bool = False) -> None:
        from rosbags.rosbag1 import Writer

        self.path = Path(path)
        if self.path.exists() and not overwrite:
            raise InputError(f"{self.path}: output exists (pass overwrite)")
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.tmp = self.path.with_name(f".{self.path.name}.tmp-{os.getpid()}")
        if self.tmp.exists():
            self.tmp.unlink()
        self._w = Writer(self.tmp)
        self._w.open()
        self._conns: dict[str, object] = {}

    def write_raw(self, topic: str, msgtype: str, data: bytes, t_ns: int) -> None:
        conn = self._conns.get(topic)
        if conn is None:
            conn = self._conns[topic] = self._w.add_connection(topic, msgtype, typestore=typestore(1))
        self._w.write(conn, int(t_ns), data)

    def add_metadata(self, name: str, data: dict[str, str]) -> None:
        pass  # ROS 1 bags have no metadata records; the rig goes on the rig topic

    def close(self) -> None:
        self._w.close()
        os.replace(self.tmp, self.path)

    def abort(self) -> None:
        try:
            self._w.close()
        except Exception:  # the bag is being thrown away; its own close error does not matter
            pass
        self.tmp.unlink(missing_ok=True)
