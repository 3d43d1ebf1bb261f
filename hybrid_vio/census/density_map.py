"""census_map.png: the run's trajectory, the counted animals by species and the density contours
(a Gaussian kernel of census.density_sigma_m over all animals), in the census's world frame."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from hybrid_vio.census.evaluate import kernel_density
from hybrid_vio.census.run_files import read_animals_csv, read_census_json

MARKERS = {"sea_cucumber": ("s", "tab:brown"), "sea_urchin": ("o", "black"), "scallop": ("^", "tab:orange"), "starfish": ("*", "tab:red")}


def write_density_map(run_dir: str | Path, out: str | Path | None = None) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from hybrid_vio.io.atomic import write_bytes_atomic
    from hybrid_vio.io.trajectory_formats import read_tum

    run_dir = Path(run_dir)
    out = Path(out) if out else run_dir / "census_map.png"
    census = read_census_json(run_dir / "census.json")
    animals = read_animals_csv(run_dir / "animals.csv")
    sigma = json.loads((run_dir / "run.json").read_text())["config"]["census"]["density_sigma_m"]
    traj = read_tum(run_dir / census["world_frame"])
    pts = np.vstack([traj.p_w[:, :2], animals.p_w[:, :2]]) if len(animals) else traj.p_w[:, :2]
    lo, hi = pts.min(axis=0) - 1.0, pts.max(axis=0) + 1.0
    fig, ax = plt.subplots(figsize=(max(6.0, min(16.0, 0.6 * (hi[0] - lo[0]) + 2)), 6.0))
    if len(animals):
        X, Y, d = kernel_density(animals.p_w[:, :2], sigma, lo, hi)
        cs = ax.contourf(X, Y, d, levels=8, cmap="Greens", alpha=0.6)
        fig.colorbar(cs, ax=ax, label="density, animals / m$^2$")
    ax.plot(traj.p_w[:, 0], traj.p_w[:, 1], "-", color="tab:blue", lw=0.8, label="trajectory")
    for name in sorted(set(animals.species.tolist())):
        m, c = MARKERS.get(name, ("x", "tab:purple"))
        sel = animals.species == name
        ax.scatter(animals.p_w[sel, 0], animals.p_w[sel, 1], marker=m, c=c, s=22, label=f"{name} ({int(sel.sum())})")
    centre = census.get("total", {}).get("density_centre")
    if centre:
        ax.plot(*centre["xy_m"], marker="*", ms=16, mfc="yellow", mec="black", ls="none", label="density centre")
    ax.set_aspect("equal")
    ax.set_xlabel("x, m")
    ax.set_ylabel("y, m")
    ax.set_title(f"census: {len(animals)} animals, {census['coverage_area_m2']:.1f} m$^2$ covered ({census['world_frame']})", fontsize=10)
    ax.legend(fontsize=8, loc="upper right")
    fig.tight_layout()
    import io

    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    plt.close(fig)
    write_bytes_atomic(out, buf.getvalue())
    return out
