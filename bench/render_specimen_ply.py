"""Renders a specimen.ply (read back from the file) from above and obliquely with the C++
rasteriser: the figure docs/reconstruction/<name>_ply_views.png.

    python bench/render_specimen_ply.py RUN_DIR/specimen.ply OUT.png [--size 320]
"""

from __future__ import annotations

import argparse

import cv2
import numpy as np

from hybrid_vio.reconstruct.ply import read_gaussian_ply
from hybrid_vio.splat import native
from hybrid_vio.splat.camera import PinholeCamera


def look_at(eye: np.ndarray, target: np.ndarray) -> np.ndarray:
    """T_w_c of a camera at ``eye`` looking at ``target`` (optical z forward, y down, world z up)."""
    z = target - eye
    z /= np.linalg.norm(z)
    x = np.cross(z, [0.0, 0.0, 1.0])
    if np.linalg.norm(x) < 1e-6:
        x = np.array([1.0, 0.0, 0.0])
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    T = np.eye(4)
    T[:3, :3] = np.stack([x, y, z], 1)
    T[:3, 3] = eye
    return T


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("ply")
    ap.add_argument("out")
    ap.add_argument("--size", type=int, default=320)
    a = ap.parse_args()
    p = read_gaussian_ply(a.ply)
    op = 1 / (1 + np.exp(-p["opacity_logits"]))
    centre = np.average(p["means"], axis=0, weights=op)  # the splats are mostly translucent after a CPU budget
    f = a.size * 2.0
    tiles = []
    for eye in (centre + [0.0, 0.0, 0.35], centre + [0.25, -0.25, 0.2], centre + [-0.3, 0.0, 0.12]):
        cam = PinholeCamera.from_pose(look_at(eye, centre), a.size, a.size, f, f, a.size / 2 - 0.5, a.size / 2 - 0.5)
        img, _ = native.render(p, cam)
        white = max(float(np.percentile(img, 99.5)), 1e-6)
        tiles.append((np.clip(img / white, 0, 1) ** (1 / 2.2) * 255 + 0.5).astype(np.uint8)[..., ::-1])
    cv2.imwrite(a.out, np.concatenate(tiles, 1))
    print(f"{len(op)} Gaussians ({int((op > 0.5).sum())} with opacity > 0.5) -> {a.out}")


if __name__ == "__main__":
    main()
