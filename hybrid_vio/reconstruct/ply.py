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


def read_gaussian_ply(path: Path) -> dict:
    """The parameters back from a PLY of :func:`write_gaussian_ply`'s layout (float32 vertex
    properties by name; other properties ignored)."""
    from hybrid_vio.errors import InputError

    data = Path(path).read_bytes()
    end = data.find(b"end_header\n")
    if not data.startswith(b"ply\n") or end < 0:
        raise InputError(f"{path}: not a PLY file")
    lines = data[:end].decode("ascii", "replace").splitlines()
    if "format binary_little_endian 1.0" not in lines:
        raise InputError(f"{path}: only binary little-endian PLY is read")
    n = int(next(ln for ln in lines if ln.startswith("element vertex")).split()[-1])
    names = [ln.split()[2] for ln in lines if ln.startswith("property float")]
    missing = [f for f in FIELDS if f not in names and not f.startswith("n")]
    if missing:
        raise InputError(f"{path}: vertex properties {missing} missing")
    rec = np.frombuffer(data[end + len(b"end_header\n") :], dtype="<f4", count=n * len(names)).reshape(n, len(names))
    col = {k: rec[:, i].astype(np.float64) for i, k in enumerate(names)}
    stack = lambda *ks: np.stack([col[k] for k in ks], 1)
    return {
        "means": stack("x", "y", "z"),
        "log_scales": stack("scale_0", "scale_1", "scale_2"),
        "quats": stack("rot_0", "rot_1", "rot_2", "rot_3"),
        "opacity_logits": col["opacity"],
        "colours": 0.5 + C0 * stack("f_dc_0", "f_dc_1", "f_dc_2"),
    }
