"""The specimen PLY reads back with a reader written against the public 3DGS layout, and the
morphometrics recover a known half-buried ellipsoid from Gaussians on its visible surface,
on a flat floor and on one with centimetre relief."""

from __future__ import annotations

import numpy as np
import pytest

from hybrid_vio.errors import InputError
from hybrid_vio.reconstruct.morpho import measure
from hybrid_vio.reconstruct.ply import write_gaussian_ply
from hybrid_vio.reconstruct.views import SpecimenBox

# the layout the reference 3DGS code (and viewers built on it) read: per vertex, float32
PUBLIC_3DGS = [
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
]


def read_3dgs_ply(path):
    """A minimal reader: ASCII header, then binary little-endian float32 vertex records."""
    data = path.read_bytes()
    end = data.index(b"end_header\n") + len(b"end_header\n")
    lines = data[:end].decode("ascii").splitlines()
    assert lines[0] == "ply" and lines[1] == "format binary_little_endian 1.0"
    n = int(next(ln for ln in lines if ln.startswith("element vertex")).split()[-1])
    props = [ln.split() for ln in lines if ln.startswith("property")]
    assert all(p[1] == "float" for p in props)
    names = [p[2] for p in props]
    rec = np.frombuffer(data[end:], dtype="<f4").reshape(n, len(names))
    return {k: rec[:, i] for i, k in enumerate(names)}


def test_ply_public_layout(tmp_path):
    rng = np.random.default_rng(0)
    n = 17
    p = {
        "means": rng.normal(size=(n, 3)),
        "log_scales": np.log(rng.uniform(0.01, 0.1, (n, 3))),
        "quats": rng.normal(size=(n, 4)),
        "opacity_logits": rng.normal(size=n),
        "colours": rng.uniform(0, 1, (n, 3)),
    }
    write_gaussian_ply(tmp_path / "s.ply", p)
    v = read_3dgs_ply(tmp_path / "s.ply")
    assert set(PUBLIC_3DGS) <= set(v)
    assert np.allclose(np.c_[v["x"], v["y"], v["z"]], p["means"], atol=1e-6)
    rgb = 0.5 + 0.28209479177387814 * np.c_[v["f_dc_0"], v["f_dc_1"], v["f_dc_2"]]
    assert np.allclose(rgb, p["colours"], atol=1e-6)
    assert np.allclose(1 / (1 + np.exp(-v["opacity"])), 1 / (1 + np.exp(-p["opacity_logits"])), atol=1e-6)
    assert np.allclose(np.exp(np.c_[v["scale_0"], v["scale_1"], v["scale_2"]]), np.exp(p["log_scales"]), rtol=1e-5)
    q = np.c_[v["rot_0"], v["rot_1"], v["rot_2"], v["rot_3"]]
    assert np.allclose(np.abs(q), np.abs(p["quats"] / np.linalg.norm(p["quats"], axis=1, keepdims=True)), atol=1e-6)


def _scallop(a=0.06, b=0.055, c=0.013, sunk=0.55, yaw=0.7, relief_m=0.0, seed=0):
    """Gaussians on what a camera above sees of a yawed ellipsoid whose centre is ``sunk * c``
    above a floor with centimetre relief (a tilt, a curvature and bumps of ``relief_m``), and
    the annotation's box (x 1.6) around it."""
    rng = np.random.default_rng(seed)
    xy = rng.uniform(-0.11, 0.11, (30000, 2))
    cy, sy = np.cos(yaw), np.sin(yaw)
    u, v = cy * xy[:, 0] + sy * xy[:, 1], -sy * xy[:, 0] + cy * xy[:, 1]

    def floor(x, y):
        return 0.05 * x - 0.03 * y + 0.4 * x * y + relief_m * (np.sin(30 * x + 1) * np.cos(25 * y) + np.sin(28 * y))

    q = (u / a) ** 2 + (v / b) ** 2
    base = floor(0.0, 0.0)
    z = np.where(q < 1, base + sunk * c + c * np.sqrt(np.clip(1 - q, 0, None)), floor(xy[:, 0], xy[:, 1]))
    z = np.maximum(z, floor(xy[:, 0], xy[:, 1])) + rng.normal(0, 0.0003, len(z))
    n = len(z)
    p = {
        "means": np.c_[xy, z] + [3.0, 1.0, -0.2],
        "log_scales": np.full((n, 3), np.log(0.0012)),
        "quats": np.tile([1.0, 0.0, 0.0, 0.0], (n, 1)),
        "opacity_logits": np.full(n, 3.0),
        "colours": np.full((n, 3), 0.5),
    }
    R = np.array([[cy, -sy, 0.0], [sy, cy, 0.0], [0.0, 0.0, 1.0]])
    box = SpecimenBox(np.array([3.0, 1.0, -0.2 + base + sunk * c]), R, np.array([a, b, c]) * 1.6)
    return p, box


@pytest.mark.parametrize("relief_m", [0.0, 0.003])
def test_morphometrics_of_a_half_buried_ellipsoid_on_relief(relief_m):
    m = measure(*_scallop(relief_m=relief_m))
    assert m["length_m"] == pytest.approx(0.12, rel=0.05)  # the acceptance: 5 %, volume 10 %
    assert m["width_m"] == pytest.approx(0.11, rel=0.05)
    assert m["height_m"] == pytest.approx(0.026, rel=0.08)
    assert m["volume_m3"] == pytest.approx(4 / 3 * np.pi * 0.06 * 0.055 * 0.013, rel=0.1)
    if relief_m == 0:  # with relief the floor under the animal is the ring's surface carried in
        assert m["visible_height_m"] == pytest.approx(1.55 * 0.013, rel=0.05)


def test_morphometrics_need_an_animal():
    p, box = _scallop()
    p["means"][:, 2] = -0.2
    with pytest.raises(InputError, match="above the floor"):
        measure(p, box)
