"""One markdown row per `hvio reconstruct` output folder: held-out PSNR (mean and per view),
SSIM, iterations, Gaussians, and the morphometrics with their errors against the truth.

    python bench/recon_table.py DIR [DIR ...]
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

KEYS = ("length_m", "width_m", "height_m", "volume_m3", "visible_height_m", "visible_volume_m3")


def row(d: Path) -> str:
    m = json.loads((d / "metrics.json").read_text())
    mo = json.loads((d / "morphometrics.json").read_text())
    views = " ".join(f"{r['psnr_db']:.1f}" for r in m["heldout"])
    cells = [d.name, f"{m['psnr_db_mean']:.1f} ({views})", f"{m['ssim_mean']:.3f}", str(m["iterations"]), str(m["gaussians"])]
    if "error" in mo:
        cells += [mo["error"]] + [""] * (len(KEYS) - 1)
    else:
        err = mo.get("rel_error", {})
        for k in KEYS:
            v = mo[k] * (1e6 if "volume" in k else 1e3)
            cells.append(f"{v:.1f} ({err[k]:+.1%})" if k in err else f"{v:.1f}")
    return "| " + " | ".join(cells) + " |"


def main() -> None:
    cols = ["run", "held-out PSNR dB, mean (views)", "SSIM", "iterations", "Gaussians", "length mm", "width mm", "height mm"]
    cols += ["volume cm^3", "visible height mm", "visible volume cm^3"]
    print("| " + " | ".join(cols) + " |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for a in sys.argv[1:]:
        print(row(Path(a)))


if __name__ == "__main__":
    main()
