"""Speed of the learned reliability weight in the C++ runtime (issue 18: <= 0.5 ms per frame for
200 features on one core): frontend::LearnedWeight, one ONNX Runtime call per frame on all its
observations, exactly as the pipeline calls it.

  .venv/bin/python bench/bench_reliability.py [--model models/reliability/reliability.onnx]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--model", type=Path, default=REPO / "models" / "reliability" / "reliability.onnx")
    ap.add_argument("--features", type=int, nargs="+", default=[50, 200, 400])
    ap.add_argument("--frames", type=int, default=2000)
    a = ap.parse_args()

    from hybrid_vio.runtime import native
    from reliability_net.model import EVIDENCE_FEATURES

    native.set_cv_threads(1)
    weight = native.LearnedWeight(str(a.model))  # intra_op_threads 1: one core
    rng = np.random.default_rng(0)
    for n in a.features:
        x = np.abs(rng.normal(1.0, 1.0, size=(n, len(EVIDENCE_FEATURES)))).astype(np.float32)
        for _ in range(50):  # warm-up
            weight.weights(x)
        per_frame = []
        for _ in range(a.frames):
            t0 = time.perf_counter()
            weight.weights(x)
            per_frame.append((time.perf_counter() - t0) * 1e3)
        per_frame.sort()
        print(f"[bench] {n:4d} features/frame: median {statistics.median(per_frame):.4f} ms, "
              f"p99 {per_frame[int(0.99 * len(per_frame))]:.4f} ms per frame (wall, one thread, incl. the Python call)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
