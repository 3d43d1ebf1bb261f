"""Gaussian PLY in the standard 3DGS layout (binary little-endian float32 vertices: x y z
nx ny nz f_dc_0..2 opacity scale_0..2 rot_0..3; opacity as a logit, scales as logs, rot as a
wxyz quaternion; colour as degree-0 SH: rgb = 0.5 + C0 f_dc) and a plain coloured point cloud."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from hybrid_vio.io.atomic import write_bytes_atomic

C0 = 0.28209479177387814
FIELDS = (
    "x",
    "y",
    "z",
    "nx",
    "ny",
    "nz",
    "f_dc_0",
    "f_dc_1",
    "f_dc_2",
    "opacity",
    "scale_0",
    "scale_1",
    "scale_2",
    "rot_0",
    "rot_1",
    "rot_2",
    "rot_3",
)


def write_gaussian_ply(path: Path, p: dict) -> None:
    n = len(p["means"])
    cols = [
        p["means"],
        np.zeros((n, 3)),
        (p["colours"] - 0.5) / C0,
        p["opacity_logits"][:, None],
        p["log_scales"],
        p["quats"] / np.linalg.norm(p["quats"], axis=1, keepdims=True),
    ]
    data = np.concatenate(cols, 1).astype("<f4")
    header = "ply\nformat binary_little_endian 1.0\n" + f"element vertex {n}\n"
    header += "".join(f"property float {f}\n" for f in FIELDS) + "end_header\n"
    write_bytes_atomic(path, header.encode("ascii") + data.tobytes())


def write_point_cloud_ply(path: Path, points: np.ndarray, rgb01: np.ndarray) -> None:
    n = len(points)
    rec = np.zeros(n, dtype=[("x", "<f4"), ("y", "<f4"), ("z", "<f4"), ("red", "u1"), ("green", "u1"), ("blue", "u1")])
    rec["x"], rec["y"], rec["z"] = points.T
    c = (np.clip(rgb01, 0, 1) * 255 + 0.5).astype(np.uint8)
    rec["red"], rec["green"], rec["blue"] = c.T
    header = (
        f"ply\nformat binary_little_endian 1.0\nelement vertex {n}\nproperty float x\nproperty float y\n"
        "property float z\nproperty uchar red\nproperty uchar green\nproperty uchar blue\nend_header\n"
    )
    write_bytes_atomic(path, header.encode("ascii") + rec.tobytes())
