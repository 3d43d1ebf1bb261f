"""One figure of a reconstruction's held-out views: per row input | target (true radiance) |
render, from the PNGs `hvio reconstruct` wrote (x2, nearest).

    python bench/heldout_grid.py RUN_DIR OUT.png [--cam cam0]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import cv2
import numpy as np


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("run")
    ap.add_argument("out")
    ap.add_argument("--cam", default="cam0")
    a = ap.parse_args()
    rows = []
    for f in sorted((Path(a.run) / "heldout").glob(f"{a.cam}_*_render.png")):
        base = str(f)[: -len("_render.png")]
        ims = [cv2.imread(base + s) for s in ("_input.png", "_target.png", "_render.png")]
        rows.append(np.concatenate([cv2.resize(i, None, fx=2, fy=2, interpolation=cv2.INTER_NEAREST) for i in ims], 1))
    if not rows:
        raise SystemExit(f"{a.run}/heldout: no {a.cam}_*_render.png")
    w = max(r.shape[1] for r in rows)
    cv2.imwrite(a.out, np.concatenate([np.pad(r, ((0, 4), (0, w - r.shape[1]), (0, 0))) for r in rows], 0))


if __name__ == "__main__":
    main()
