"""Re-measure reconstructions from their specimen.ply (morphometrics without retraining):
rewrites DIR/morphometrics.json with the current hybrid_vio.reconstruct.morpho and the truth.

    python bench/remeasure.py --seq SEQ --animal ID DIR [DIR ...]   (ID: the true animal)
    python bench/remeasure.py --seq SEQ --run RUN --animal CENSUS_ID DIR ...
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from hybrid_vio.errors import InputError
from hybrid_vio.reconstruct.morpho import measure
from hybrid_vio.reconstruct.pipeline import _truth_table, _world
from hybrid_vio.reconstruct.ply import read_gaussian_ply
from hybrid_vio.reconstruct.truth import true_dimensions
from hybrid_vio.reconstruct.views import animal_box


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seq", required=True)
    ap.add_argument("--animal", type=int, required=True)
    ap.add_argument("--run")
    ap.add_argument("dirs", nargs="+")
    a = ap.parse_args()
    seq_dir = Path(a.seq)
    if a.run:
        from hybrid_vio.reconstruct.poses import census_box, census_row, match_true_animal, run_trajectory

        row = census_row(Path(a.run), a.animal)
        box = census_box(row)
        true_id, _ = match_true_animal(Path(a.run), run_trajectory(Path(a.run))[1], seq_dir, row)
    else:
        box, _ = animal_box(seq_dir, a.animal)
        true_id = a.animal
    _, _, world = _world(seq_dir)
    truth = _truth_table(true_dimensions(world, true_id))
    for d in map(Path, a.dirs):
        try:
            m = measure(read_gaussian_ply(d / "specimen.ply"), box)
            m["truth"] = truth
            m["rel_error"] = {k: m[k] / truth[k] - 1 for k in truth}
        except InputError as exc:
            m = {"error": str(exc)}
        (d / "morphometrics.json").write_text(json.dumps(m, indent=1) + "\n")
        print(d, {k: round(v, 3) for k, v in m.get("rel_error", {}).items()} or m.get("error"))


if __name__ == "__main__":
    main()
