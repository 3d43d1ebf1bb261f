"""The survey report's census (issue 21, docs/census.md): the paper's Table 2 (count, coverage
area, density, centre of maximum density per species), the density map and the sub-region grid,
read from the run folder's census.json / animals.csv; census.csv beside the report."""

from __future__ import annotations

import csv
import io
from dataclasses import dataclass
from pathlib import Path

from hybrid_vio.report.results import Figure, NotRun

CENSUS_OFF = NotRun(
    "the run's config has census.enabled false, or the census wrote no census.json (see Run health); no number is shown in its place."
)


@dataclass(frozen=True)
class CensusRow:
    species: str
    count: int
    coverage_area_m2: float
    density_per_m2: float
    centre_xy_m: tuple[float, float] | None


@dataclass(frozen=True)
class CensusResult:
    source: str
    world_frame: str
    rows: tuple[CensusRow, ...]  # per species, then "all"
    grid_cell_m: float
    densest_cells: tuple[tuple[float, float, float, int, float], ...]  # (x0, y0, covered m2, count, density)
    csv_file: str = "census.csv"
    figure: Figure | None = None
    truth: dict | None = None  # `hvio eval census`'s JSON where the recording has the true animals


def _truth(run_dir: Path, seq: Path | None) -> dict | None:
    """`hvio eval census` on the run, where the recording is a simulated one (animals.json)."""
    if seq is None or not (seq / "animals.json").is_file() or not (run_dir / "animals.csv").is_file():
        return None
    from hybrid_vio.census.evaluate import evaluate_census
    from hybrid_vio.errors import InputError

    try:
        return evaluate_census(run_dir, seq)
    except InputError:  # e.g. too few poses to align: the census stands without its score
        return None


def _row(name: str, s: dict) -> CensusRow:
    c = s.get("density_centre")
    return CensusRow(
        name,
        int(s["count"]),
        float(s["coverage_area_m2"]),
        float(s["density_per_m2"]),
        (float(c["xy_m"][0]), float(c["xy_m"][1])) if c else None,
    )


def census_stage(run_dir: Path, out: Path, seq: Path | None = None) -> CensusResult | NotRun:
    """The census of the run folder, census.csv written into ``out``; NotRun when there is none."""
    from hybrid_vio.census.run_files import read_census_json
    from hybrid_vio.io.atomic import write_text_atomic

    if not (run_dir / "census.json").is_file():
        return CENSUS_OFF
    doc = read_census_json(run_dir / "census.json")
    rows = [_row(n, s) for n, s in doc["species"].items()] + [_row("all", doc["total"])]
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["species", "count", "coverage_area_m2", "density_per_m2", "centre_x_m", "centre_y_m"])
    for r in rows:
        cx, cy = r.centre_xy_m if r.centre_xy_m else ("", "")
        w.writerow([r.species, r.count, f"{r.coverage_area_m2:.2f}", f"{r.density_per_m2:.4f}", cx, cy])
    write_text_atomic(out / "census.csv", buf.getvalue())
    cells = sorted(doc["grid"]["cells"], key=lambda c: -c["density_per_m2"])[:8]
    densest = tuple((c["x0_m"], c["y0_m"], c["covered_m2"], c["count"], c["density_per_m2"]) for c in cells)
    fig = None
    png = run_dir / "census_map.png"
    if png.is_file():
        fig = Figure(
            str(png.relative_to(out)),
            "Trajectory, counted animals by species, density contours and the centre of maximum density (census.json world frame).",
        )
    return CensusResult(
        doc.get("source", ""),
        doc["world_frame"],
        tuple(rows),
        float(doc["grid"]["cell_m"]),
        densest,
        figure=fig,
        truth=_truth(run_dir, seq),
    )
