"""Per-frame track counts of the C++ front-end on an ASL stereo sequence: tracks carried from the
previous frame, fresh corners, stereo matches. Shows where a scene runs out of texture (the
tank_survey stretch a late start or a restart lands in, docs/estimator.md).

    .venv/bin/python bench/track_counts.py SEQ --config configs/runtime/tank_survey.yaml --every 5
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import cv2

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("sequence", type=Path, help="ASL folder (with mav0/cam0 and mav0/cam1)")
    ap.add_argument("--config", default="", help="runtime YAML (its frontend: section is used)")
    ap.add_argument("--every", type=int, default=5, help="print every n-th frame")
    a = ap.parse_args()
    from hybrid_vio.runtime import native as rt

    mav0 = a.sequence / "mav0"
    left = rt.read_euroc_camera(str(mav0 / "cam0" / "sensor.yaml"), "cam0")
    right = rt.read_euroc_camera(str(mav0 / "cam1" / "sensor.yaml"), "cam1")
    t0, p0, _ = rt.read_asl_images(str(mav0 / "cam0"))
    t1, p1, _ = rt.read_asl_images(str(mav0 / "cam1"))
    right_of = {int(t): p for t, p in zip(t1, p1)}
    fe = rt.Frontend(left, right, a.config)
    print("frame t_s tracked detected stereo")
    for i, (t, path) in enumerate(zip(t0, p0)):
        if int(t) not in right_of:
            continue
        r = fe.process_stereo(int(t), cv2.imread(path, cv2.IMREAD_GRAYSCALE), cv2.imread(right_of[int(t)], cv2.IMREAD_GRAYSCALE))
        if i % a.every == 0:
            s = r["stats"]
            print(f"{i} {(int(t) - int(t0[0])) * 1e-9:.2f} {s['tracked']} {s['detected']} {s['stereo_matched']}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
