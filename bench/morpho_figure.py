"""The morphometrics' view of a reconstruction: the height map of its Gaussians above the fitted
floor (colour, 0-40 mm; black: never seen), the footprint's outline (white) and the coverage
(grey), from DIR/specimen.ply and the animal's box.

    python bench/morpho_figure.py DIR OUT.png --seq SEQ --animal ID [--run RUN]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import cv2
import numpy as np

from hybrid_vio.reconstruct.morpho import animal_footprint, height_map
from hybrid_vio.reconstruct.ply import read_gaussian_ply
from hybrid_vio.reconstruct.views import animal_box


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("run_dir")
    ap.add_argument("out")
    ap.add_argument("--seq", required=True)
    ap.add_argument("--animal", type=int, required=True)
    ap.add_argument("--run")
    a = ap.parse_args()
    if a.run:
        from hybrid_vio.reconstruct.poses import census_box, census_row

        box = census_box(census_row(Path(a.run), a.animal))
    else:
        box, _ = animal_box(Path(a.seq), a.animal)
    hm = height_map(read_gaussian_ply(Path(a.run_dir) / "specimen.ply"), box)
    above, foot, _ = animal_footprint(hm, 0.12)
    img = cv2.applyColorMap((np.clip(np.nan_to_num(above, nan=0) / 0.04, 0, 1) * 255).astype(np.uint8), cv2.COLORMAP_JET)
    img[~np.isfinite(above)] = 0
    img[foot & ~cv2.erode(foot.astype(np.uint8), np.ones((3, 3))).astype(bool)] = 255
    cover = cv2.cvtColor((np.clip(hm.cover, 0, 1) * 255).astype(np.uint8), cv2.COLOR_GRAY2BGR)
    out = np.concatenate([img, np.full((img.shape[0], 4, 3), 255, np.uint8), cover], 1)
    cv2.imwrite(a.out, cv2.resize(out, None, fx=2, fy=2, interpolation=cv2.INTER_NEAREST))


if __name__ == "__main__":
    main()
