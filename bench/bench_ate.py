"""ATE (and RPE) time for a large trajectory pair: association + Sim(3)/SE(3) alignment + errors.

    .venv/bin/python bench/bench_ate.py [--poses 100000] [--repeat 5]

Target (issue 5): ATE of a 100,000-pose pair in under 1 s. Prints the best of --repeat runs of
each stage on a simulated pair (noise, drift, scale, time offset, jittered stamps, 90 % of the
estimate kept so the association has work to do).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # this checkout's hybrid_vio, not an installed one

from hybrid_vio.eval.alignment import align  # noqa: E402
from hybrid_vio.eval.association import associate
from hybrid_vio.eval.metrics import ate, rpe
from hybrid_vio.eval.perturb import Perturbation, lissajous, perturb


def best_of(repeat, fn):
    times, out = [], None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return min(times), out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--poses", type=int, default=100_000)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--align", default="se3", choices=("none", "se3", "sim3", "posyaw"))
    a = ap.parse_args()
    gt = lissajous(a.poses, 200.0, seed=0)
    est = perturb(
        gt,
        Perturbation(
            scale=1.05,
            rotvec_rad=(0.0, 0.0, 0.5),
            translation_m=(1, 2, 0),
            position_noise_m=0.02,
            rotation_noise_rad=0.002,
            drift_m_per_s=(1e-3, 0, 0),
            time_offset_s=0.0,
            stamp_jitter_s=0.001,
            keep_fraction=0.9,
            seed=1,
        ),
    )

    def full_ate():
        pair = associate(gt, est, 0.01, 0.0)
        al = align(pair.p_est, pair.p_gt, a.align)
        return pair, ate(pair.with_estimate(*al.apply(pair.p_est, pair.R_est)))

    t_assoc, pair = best_of(a.repeat, lambda: associate(gt, est, 0.01, 0.0))
    t_align, al = best_of(a.repeat, lambda: align(pair.p_est, pair.p_gt, a.align))
    t_apply, moved = best_of(a.repeat, lambda: al.apply(pair.p_est, pair.R_est))
    aligned = pair.with_estimate(*moved)
    t_err, res = best_of(a.repeat, lambda: ate(aligned))
    t_total, (pair2, res2) = best_of(a.repeat, full_ate)
    t_rpe_f, _ = best_of(a.repeat, lambda: rpe(aligned, 1, "frames"))
    t_rpe_m, _ = best_of(a.repeat, lambda: rpe(aligned, 1.0, "m"))
    print(f"pair: {len(gt)} ground-truth poses, {len(est)} estimate poses, {len(pair)} matched; align {a.align}")
    print(f"  association              {t_assoc * 1e3:8.1f} ms")
    print(f"  alignment                {t_align * 1e3:8.1f} ms")
    print(f"  applying the alignment   {t_apply * 1e3:8.1f} ms")
    print(f"  ATE errors + statistics  {t_err * 1e3:8.1f} ms (translation and rotation)")
    print(f"  ATE total                {t_total * 1e3:8.1f} ms   (target < 1000 ms: {'met' if t_total < 1 else 'NOT met'})")
    print(f"  RPE 1 frame              {t_rpe_f * 1e3:8.1f} ms")
    print(f"  RPE 1 m                  {t_rpe_m * 1e3:8.1f} ms")
    import tempfile

    from hybrid_vio.io.trajectory_formats import read_tum, write_tum

    with tempfile.TemporaryDirectory() as d:
        path = Path(d) / "est.tum"
        t_write, _ = best_of(1, lambda: write_tum(path, est))
        t_read, _ = best_of(1, lambda: read_tum(path))
    print(f"  (files, not in the target: write TUM {t_write * 1e3:.0f} ms, read TUM {t_read * 1e3:.0f} ms)")
    print(f"  ATE rmse {res2.trans.rmse:.4f} m, rotation rmse {np.degrees(res2.rot.rmse):.3f} deg (best of {a.repeat} runs each)")


if __name__ == "__main__":
    main()
