"""Procedural sea-floor frames (green, turbid, with urchin-, cucumber- and scallop-like shapes)
for the demo and the tests; no real data needed. BGR uint8, as OpenCV and the runtime take."""

from __future__ import annotations

import cv2
import numpy as np


def render_seafloor(seed: int = 0, w: int = 400, h: int = 300) -> np.ndarray:
    rng = np.random.default_rng(seed)
    img = np.zeros((h, w, 3), np.float32)
    img[:] = (95, 135, 55)  # green water over sand (BGR)
    yy = np.linspace(0, 1, h)[:, None, None]
    img *= 0.75 + 0.4 * yy  # brighter towards the camera
    img += cv2.GaussianBlur(rng.normal(0, 25, (h, w, 1)).astype(np.float32), (0, 0), 3)[..., None].reshape(h, w, 1)
    img = img.clip(0, 255).astype(np.uint8)
    for _ in range(int(rng.integers(3, 7))):  # urchins: dark discs with spines
        c = (int(rng.integers(30, w - 30)), int(rng.integers(30, h - 30)))
        r = int(rng.integers(10, 22))
        for a in np.linspace(0, 2 * np.pi, 40, endpoint=False):
            tip = (int(c[0] + 1.5 * r * np.cos(a)), int(c[1] + 1.5 * r * np.sin(a)))
            cv2.line(img, c, tip, (25, 30, 20), 1)
        cv2.circle(img, c, r, (20, 25, 18), -1)
    for _ in range(int(rng.integers(1, 4))):  # sea cucumbers: elongated brown bodies with bumps
        c = (int(rng.integers(50, w - 50)), int(rng.integers(40, h - 40)))
        ang = float(rng.uniform(0, 180))
        cv2.ellipse(img, c, (int(rng.integers(25, 40)), int(rng.integers(8, 13))), ang, 0, 360, (40, 60, 75), -1)
        for _ in range(12):
            o = rng.normal(0, 1, 2) * (12, 4)
            ca, sa = np.cos(np.radians(ang)), np.sin(np.radians(ang))
            p = (int(c[0] + ca * o[0] - sa * o[1]), int(c[1] + sa * o[0] + ca * o[1]))
            cv2.circle(img, p, 2, (70, 95, 110), -1)
    for _ in range(int(rng.integers(0, 3))):  # scallops: light fans with ribs
        c = (int(rng.integers(30, w - 30)), int(rng.integers(30, h - 30)))
        r = int(rng.integers(12, 20))
        cv2.ellipse(img, c, (r, int(r * 0.8)), 0, 180, 360, (150, 175, 185), -1)
        for a in np.linspace(200, 340, 7):
            cv2.line(img, c, (int(c[0] + r * np.cos(np.radians(a))), int(c[1] + 0.8 * r * np.sin(np.radians(a)))), (120, 140, 150), 1)
    haze = np.full_like(img, (110, 150, 70))
    return cv2.addWeighted(cv2.GaussianBlur(img, (3, 3), 0), 0.8, haze, 0.2, 0)
