"""C++ detector speed, single-threaded (issue 8, acceptance 3: >= 30 FPS at the model's input size).

    .venv/bin/python bench/bench_detector.py [--model ONNX] [--image JPG] [--runs 200]

Times hvio::perception::Detector through the Python extension (the call overhead is included):
the whole detect() (letterbox + normalisation, ONNX Runtime with 1 intra-op thread, decoding +
NMS) on an image of the model's input size and on a 400x300 UODD-sized one, and the graph alone.
Prints median and p99 in ms and the FPS they imply. On a shared machine the p99 shows the
neighbours: compare medians.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))


def _stats(fn, runs: int, warmup: int = 10) -> dict:
    for _ in range(warmup):
        fn()
    t = []
    for _ in range(runs):
        t0 = time.perf_counter()
        fn()
        t.append((time.perf_counter() - t0) * 1e3)
    t = np.array(t)
    med, p99 = float(np.median(t)), float(np.percentile(t, 99))
    return {"median_ms": round(med, 3), "p99_ms": round(p99, 3), "fps_median": round(1e3 / med, 1), "fps_p99": round(1e3 / p99, 1)}


def main() -> int:
    import cv2

    from hybrid_vio.eval.detector_eval import DEFAULT_MODEL
    from hybrid_vio.runtime import native

    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--model", default=str(DEFAULT_MODEL))
    ap.add_argument("--image", help="a real image (default: a procedural sea-floor image)")
    ap.add_argument("--runs", type=int, default=200)
    a = ap.parse_args()

    det = native.Detector(a.model, score_threshold=0.3, intra_op_threads=1)
    w, h = det.input_size
    if a.image:
        img = cv2.imread(a.image)
        if img is None:
            sys.exit(f"{a.image}: not readable")
    else:
        from detection_training.procedural import render_seafloor

        img = render_seafloor(0)
    at_input = cv2.resize(img, (w, h), interpolation=cv2.INTER_AREA)
    img400 = cv2.resize(img, (400, 300), interpolation=cv2.INTER_AREA)
    x, _ = det.preprocess(at_input)
    report = {
        "model": a.model,
        "input_size_wh": [w, h],
        "threads": 1,
        "runs": a.runs,
        "detect_at_input_size": _stats(lambda: det.detect(at_input), a.runs),
        "detect_400x300": _stats(lambda: det.detect(img400), a.runs),
        "graph_only": _stats(lambda: det.infer(x), a.runs),
        "n_detections_400x300": len(det.detect(img400)),
    }
    print(json.dumps(report, indent=2))
    r = report["detect_at_input_size"]
    print(
        f"C++ detector {w}x{h}, 1 thread: median {r['median_ms']:.2f} ms ({r['fps_median']:.1f} FPS), "
        f"p99 {r['p99_ms']:.2f} ms ({r['fps_p99']:.1f} FPS); target >= 30 FPS: "
        f"{'met' if r['fps_median'] >= 30 else 'NOT met'} at the median"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
