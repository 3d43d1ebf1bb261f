"""Medium fits of every model on a sequence (or real frames) against the truth, as a table;
``--write-truth FILE`` writes the simulated water as a medium.json (the oracle correction of
docs/reconstruction.md: it isolates the reconstruction from the fit).

    python bench/bench_medium.py --seq SEQ [--frames 8]
    python bench/bench_medium.py --seq SEQ --write-truth truth_medium.json
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from hybrid_vio.medium.report import fit_frames, medium_doc
from hybrid_vio.medium.samples import sequence_frames, truth_of


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seq", required=True)
    ap.add_argument("--frames", type=int, default=8)
    ap.add_argument("--write-truth")
    a = ap.parse_args()
    frames = sequence_frames(Path(a.seq), a.frames)
    truth = truth_of(frames)
    if a.write_truth:  # with the water's scatter albedo: the lamps' backscatter is taken off too
        from hybrid_vio.sim.config import load_scene

        albedo = load_scene(frames.info["scene"]).water.scatter_albedo
        fits = [
            {"params": {"J": 0.0, "beta_per_m": b, "B": B, "lamp_scatter": albedo}, "sigma": {}, "rms": 0.0, "n": 0}
            for b, B in zip(truth["beta_per_m"], truth["B"])
        ]
        doc = {"model": "m7", "source": f"truth of {frames.info['scene']} (oracle)", "fits": fits}
        Path(a.write_truth).write_text(json.dumps(doc, indent=1) + "\n")
        return
    print(f"truth: beta {truth['beta_per_m']}  B {truth['B']}")
    print(f"{'model':8s} {'channel':7s} {'beta':>8s} {'+-':>7s} {'B':>7s} {'+-':>7s} {'err beta':>9s} {'err B':>7s} {'rms':>7s}")
    for model in ("m7", "lamps", "seathru"):
        fits = fit_frames(frames, model)
        doc = medium_doc(frames, fits)
        for c, f in enumerate(fits):
            kb = "beta_per_m" if "beta_per_m" in f.params else "beta_D_per_m"
            print(
                f"{model:8s} {c:7d} {f.beta_per_m:8.3f} {f.sigma[kb]:7.3f} {f.B:7.3f} {f.sigma['B']:7.3f} "
                f"{doc['rel_error']['beta_per_m'][c]:9.1%} {doc['rel_error']['B'][c]:7.1%} {f.rms:7.4f}"
            )


if __name__ == "__main__":
    main()
