"""Frames, time and units, as docs/conventions.md states them (mirrors hvio/core/conventions.h).

- ``T_a_b`` maps points from frame b into frame a; ``w`` world (z up), ``b`` body = IMU,
  ``c0``/``c1`` cameras (optical frame: x right, y down, z forward).
- Timestamps are ``int64`` nanoseconds on the IMU clock; seconds only at file boundaries.
"""

from __future__ import annotations

import numpy as np

GRAVITY_MPS2 = 9.81
NS_PER_S = 1_000_000_000
G_W = np.array([0.0, 0.0, -GRAVITY_MPS2])  # gravity in the world frame, m/s^2


def ns_to_s(t_ns):
    """Seconds (float64) from int64 nanoseconds; exact to the ns for spans below ~100 days."""
    return np.asarray(t_ns, dtype=np.int64).astype(np.float64) * 1e-9


def s_to_ns(t_s):
    """Nearest int64 nanoseconds from seconds (a plain cast would truncate 0.3 s to 299999999)."""
    return np.rint(np.asarray(t_s, dtype=np.float64) * 1e9).astype(np.int64)
