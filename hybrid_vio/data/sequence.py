"""``Sequence``: one time-ordered stream of sensor messages from any reader.

A reader implements four small methods (``_read_imu``, ``_read_pressure``, ``_read_images``,
``_where``) and ``groundtruth``; this base adds, once for every format: the stream checks
(stamps in ns, strictly increasing, no IMU gaps), stereo pairing, decoding with the size check
against the rig, and the time-ordered merge. Readers stream: nothing here holds more than one
message per stream.
"""

from __future__ import annotations

import heapq
import warnings
from abc import ABC, abstractmethod
from collections.abc import Iterator
from dataclasses import dataclass, field

import numpy as np

from hybrid_vio.data.encoded import EncodedFrame
from hybrid_vio.data.messages import ImuSample, Message, MonoFrame, PressureSample, StereoFrame
from hybrid_vio.data.rig import Rig
from hybrid_vio.errors import InputError
from hybrid_vio.trajectory import Trajectory

MIN_PLAUSIBLE_NS = 100 * 1_000_000_000  # a stamp below 100 s in ns is almost surely seconds
MAX_STAMP_NS = 2**63 - 1  # stamps are int64 ns downstream (numpy, the C++ runtime, MCAP log times)
DEFAULT_MAX_IMU_GAP_NS = 100_000_000  # 0.1 s: 20 samples at 200 Hz; longer means lost data


@dataclass
class ReadReport:
    """Recoverable oddities met while reading (skipped, counted, warned once each)."""

    missing_images: int = 0
    unpaired_stereo: int = 0
    skipped: dict[str, int] = field(default_factory=dict)  # other kinds, by name
    notes: list[str] = field(default_factory=list)

    def note(self, msg: str) -> None:
        if msg not in self.notes:
            self.notes.append(msg)
            warnings.warn(msg, stacklevel=3)

    def count(self, kind: str, n: int = 1) -> None:
        self.skipped[kind] = self.skipped.get(kind, 0) + n

    def total(self) -> int:
        return self.missing_images + self.unpaired_stereo + sum(self.skipped.values())


def checked_stream(messages, where: str, max_gap_ns: int | None = None):
    """Passes messages through, raising InputError on stamps that are not ns, repeat, go back,
    or (for the IMU) leave a gap longer than ``max_gap_ns``."""
    prev = None
    for m in messages:
        t = m.t_ns
        if t < MIN_PLAUSIBLE_NS:
            raise InputError(f"{where}: stamp {t} ns looks like seconds (or is unset), not ns since the epoch")
        if t > MAX_STAMP_NS:
            raise InputError(f"{where}: stamp {t} ns is past the int64 range")
        if prev is not None:
            if t == prev:
                raise InputError(f"{where}: stamp {t} ns is duplicated")
            if t < prev:
                raise InputError(f"{where}: stamp {t} ns is not increasing (previous {prev} ns)")
            if max_gap_ns is not None and t - prev > max_gap_ns:
                raise InputError(
                    f"{where}: IMU gap of {(t - prev) / 1e6:.1f} ms between {prev} ns and {t} ns "
                    f"(at most {max_gap_ns / 1e6:.1f} ms allowed)"
                )
        prev = t
        yield m


class Sequence(ABC):
    """Base of every reader. Public: ``rig``, ``report``, ``source``, ``groundtruth``,
    ``iter_imu``, ``iter_pressure``, ``iter_images``, ``iter_frames``, ``iter_messages``,
    ``iter_encoded``."""

    rig: Rig
    report: ReadReport
    source: str
    max_imu_gap_ns: int | None = DEFAULT_MAX_IMU_GAP_NS

    # --- what a reader implements -------------------------------------------------------
    @abstractmethod
    def _read_imu(self) -> Iterator[ImuSample]: ...

    def _read_pressure(self) -> Iterator[PressureSample]:
        return iter(())

    @abstractmethod
    def _read_images(self, cam_id: int) -> Iterator[EncodedFrame]:
        """One camera's images, stamps already on the IMU clock."""

    @abstractmethod
    def _where(self, stream: str) -> str:
        """Names the file and topic/column of a stream ('imu', 'pressure', 'cam0', ...)."""

    @property
    def groundtruth(self) -> Trajectory | None:
        return None

    # --- provided ------------------------------------------------------------------------
    def iter_imu(self) -> Iterator[ImuSample]:
        return checked_stream(self._read_imu(), self._where("imu"), self.max_imu_gap_ns)

    def iter_pressure(self) -> Iterator[PressureSample]:
        return checked_stream(self._read_pressure(), self._where("pressure"))

    def iter_images(self, cam_id: int) -> Iterator[EncodedFrame]:
        where = self._where(f"cam{cam_id}")
        cam = self.rig.cameras[cam_id]
        for f in checked_stream(self._read_images(cam_id), where):
            w, h = f.image.size()
            if (w, h) != (cam.width, cam.height):
                raise InputError(
                    f"{f.image.source}: image at {f.t_ns} ns is {w}x{h}, {cam.name}'s calibrated resolution is {cam.width}x{cam.height}"
                )
            yield f

    def _decode(self, f: EncodedFrame) -> np.ndarray:
        img = f.image.decode()
        cam = self.rig.cameras[f.cam_id]
        if img.shape[:2] != (cam.height, cam.width):
            raise InputError(
                f"{f.image.source}: image at {f.t_ns} ns is {img.shape[1]}x{img.shape[0]}, "
                f"{cam.name}'s calibrated resolution is {cam.width}x{cam.height}"
            )
        if not (img.ndim == 2 or (img.ndim == 3 and img.shape[2] == 3)) or img.dtype not in (np.uint8, np.uint16):
            channels = 1 if img.ndim == 2 else img.shape[2]
            raise InputError(
                f"{f.image.source}: image at {f.t_ns} ns has {channels} channels of {img.dtype}; expected grey or BGR, 8 or 16 bits"
            )
        return img

    def iter_frames(self) -> Iterator[MonoFrame | StereoFrame]:
        """Mono frames, or stereo pairs with equal stamps (an image without its partner is
        skipped and counted in ``report.unpaired_stereo``)."""
        if not self.rig.is_stereo:
            for f in self.iter_images(0):
                yield MonoFrame(f.t_ns, 0, self._decode(f))
            return
        left, right = self.iter_images(0), self.iter_images(1)
        a, b = next(left, None), next(right, None)
        while a is not None and b is not None:
            if a.t_ns == b.t_ns:
                yield StereoFrame(a.t_ns, self._decode(a), self._decode(b))
                a, b = next(left, None), next(right, None)
            elif a.t_ns < b.t_ns:
                self.report.unpaired_stereo += 1
                a = next(left, None)
            else:
                self.report.unpaired_stereo += 1
                b = next(right, None)
        rest = sum(1 for _ in left) + sum(1 for _ in right) + (a is not None) + (b is not None)
        self.report.unpaired_stereo += rest
        if self.report.unpaired_stereo:
            self.report.note(f"{self.source}: {self.report.unpaired_stereo} images without a stereo partner at the same stamp; skipped")

    def iter_messages(self) -> Iterator[Message]:
        """All messages merged by time; at equal stamps IMU comes first, then pressure, then
        the frame, so a frame always follows the IMU reading that reaches it."""
        streams = [
            ((m.t_ns, 0, m) for m in self.iter_imu()),
            ((m.t_ns, 1, m) for m in self.iter_pressure()),
            ((m.t_ns, 2, m) for m in self.iter_frames()),
        ]
        for _, _, m in heapq.merge(*streams, key=lambda x: x[:2]):
            yield m

    def iter_encoded(self) -> Iterator[ImuSample | PressureSample | EncodedFrame]:
        """Like iter_messages but each camera's images stay encoded and unpaired (converters)."""
        streams = [((m.t_ns, 0, m) for m in self.iter_imu()), ((m.t_ns, 1, m) for m in self.iter_pressure())]
        streams += [((f.t_ns, 2 + k, f) for f in self.iter_images(k)) for k in range(len(self.rig.cameras))]
        for _, _, m in heapq.merge(*streams, key=lambda x: x[:2]):
            yield m

    def describe(self) -> dict:
        gt = self.groundtruth
        return {
            "source": self.source,
            "format": type(self).__name__,
            "rig": self.rig.name,
            "cameras": [f"{c.name} {c.width}x{c.height} {c.distortion_model}" for c in self.rig.cameras],
            "pressure": self.rig.pressure is not None,
            "groundtruth_poses": 0 if gt is None else len(gt),
        }
