"""Images as their source stores them (PNG/JPEG bytes or raw pixels), decoded on demand.

Converters pass these through unchanged, which keeps a conversion lossless (a PNG copied
from an ASL folder into MCAP and back is the same file) and avoids a decode/encode per frame.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass
from typing import Literal

import cv2
import numpy as np

from hybrid_vio.errors import InputError

ImageFormat = Literal["png", "jpeg", "raw"]
RAW_ENCODINGS = {
    "mono8": (np.uint8, 1),
    "8UC1": (np.uint8, 1),
    "bgr8": (np.uint8, 3),
    "rgb8": (np.uint8, 3),
    "mono16": (np.uint16, 1),
    "16UC1": (np.uint16, 1),
}
_PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


@dataclass(frozen=True)
class EncodedImage:
    data: bytes
    format: ImageFormat
    source: str  # file or "bag:topic", named in errors
    width: int = 0  # raw only (PNG/JPEG carry their own size)
    height: int = 0
    encoding: str = "mono8"  # raw only: ROS encoding
    step: int = 0  # raw only: bytes per row

    def size(self) -> tuple[int, int]:
        """(width, height) without decoding where the format allows it."""
        if not self.data:
            raise InputError(f"{self.source}: image is empty (0 bytes)")
        if self.format == "raw":
            return self.width, self.height
        if self.format == "png":
            if len(self.data) < 24 or not self.data.startswith(_PNG_MAGIC):
                raise InputError(f"{self.source}: image is not a PNG ({len(self.data)} bytes)")
            w, h = struct.unpack(">II", self.data[16:24])
            return int(w), int(h)
        img = self.decode()
        return img.shape[1], img.shape[0]

    def decode(self) -> np.ndarray:
        if not self.data:
            raise InputError(f"{self.source}: image is empty (0 bytes)")
        if self.format == "raw":
            if self.encoding not in RAW_ENCODINGS:
                raise InputError(f"{self.source}: image encoding '{self.encoding}' is not one of {sorted(RAW_ENCODINGS)}")
            dtype, ch = RAW_ENCODINGS[self.encoding]
            item = np.dtype(dtype).itemsize
            row = self.width * ch * item
            step = self.step or row
            if self.width <= 0 or self.height <= 0 or step < row or len(self.data) < step * self.height:
                raise InputError(
                    f"{self.source}: image of {self.width}x{self.height} {self.encoding} (step {step}) "
                    f"needs {step * self.height} bytes, has {len(self.data)}"
                )
            buf = np.frombuffer(self.data, dtype=np.uint8, count=step * self.height).reshape(self.height, step)
            img = np.ascontiguousarray(buf[:, :row]).view(dtype).reshape(self.height, self.width, ch)
            img = img[:, :, 0] if ch == 1 else img
            return img[:, :, ::-1].copy() if self.encoding == "rgb8" else img
        try:
            img = cv2.imdecode(np.frombuffer(self.data, dtype=np.uint8), cv2.IMREAD_UNCHANGED)
        except cv2.error as exc:  # OpenCV refuses a header with an absurd size this way
            raise InputError(f"{self.source}: {self.format} image ({len(self.data)} bytes) does not decode ({exc.err})") from None
        if img is None or img.size == 0:
            raise InputError(f"{self.source}: {self.format} image ({len(self.data)} bytes) is not decodable")
        return img

    @staticmethod
    def from_array(img: np.ndarray, source: str = "<memory>") -> EncodedImage:
        img = np.ascontiguousarray(img)
        if img.size == 0:
            raise InputError(f"{source}: image is empty")
        if img.ndim == 2:
            enc = "mono8" if img.dtype == np.uint8 else "mono16"
        elif img.ndim == 3 and img.shape[2] == 3 and img.dtype == np.uint8:
            enc = "bgr8"
        else:
            raise InputError(f"{source}: unsupported image array {img.dtype} {img.shape}")
        return EncodedImage(
            img.tobytes(), "raw", source, img.shape[1], img.shape[0], enc, img.shape[1] * img.itemsize * (1 if img.ndim == 2 else 3)
        )

    def to_png(self, compression: int = 1) -> bytes:
        if self.format == "png":
            return self.data
        ok, buf = cv2.imencode(".png", self.decode(), [cv2.IMWRITE_PNG_COMPRESSION, compression])
        if not ok:
            raise InputError(f"{self.source}: could not encode as PNG")
        return buf.tobytes()


@dataclass(frozen=True)
class EncodedFrame:
    """One camera's image at t_ns (IMU clock), still encoded."""

    t_ns: int
    cam_id: int
    image: EncodedImage
