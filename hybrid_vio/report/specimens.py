"""``hvio survey --reconstruct N``: the N census animals seen most often, each rebuilt as 3D
Gaussians by ``hvio reconstruct`` (docs/reconstruction.md), with a held-out render and its
morphometrics for the report.

The reconstruction works on simulated sequences today: it takes the simulator's poses, depth
and the animal's box from animals.json, so each census animal is first matched to the true
animal of its species nearest to it (after aligning the run's world to the truth, as
``hvio eval census`` does). No radiance correction: the medium fit is not identifiable on
lamp-lit scenes yet (docs/reconstruction.md section 1).
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from hybrid_vio.errors import InputError
from hybrid_vio.report.results import Figure, NotRun

MATCH_RADIUS_M = 0.3  # the census evaluation's matching radius


@dataclass(frozen=True)
class SpecimenRow:
    census_id: int
    species: str
    observations: int
    true_id: int | None
    psnr_db: float | None  # held-out views, mean
    morph: tuple[tuple[str, float, float | None], ...]  # (measure, value, relative error vs truth)
    render: Figure | None
    note: str = ""  # why it was not rebuilt, or what failed


@dataclass(frozen=True)
class SpecimensResult:
    rows: tuple[SpecimenRow, ...]
    train_budget_s: float


def _census_animals(run_dir: Path):
    import csv

    from hybrid_vio.census.run_files import read_animals_csv

    counted = read_animals_csv(run_dir / "animals.csv")
    with open(run_dir / "animals.csv", newline="") as f:
        ids = [int(r["id"]) for r in csv.DictReader(f)]
    return counted, np.array(ids, dtype=np.int64)


def _true_match(seq: Path, run_dir: Path, species: str, p_run: np.ndarray) -> int | None:
    from hybrid_vio.census.evaluate import run_alignment
    from hybrid_vio.census.run_files import read_census_json

    census = read_census_json(run_dir / "census.json")
    al, _ = run_alignment(run_dir, census, seq)
    p_gt = al.apply(p_run[None], np.eye(3))[0][0]
    animals = json.loads((seq / "animals.json").read_text())["animals"]
    cands = [(np.linalg.norm(np.array(a["p_w_m"]) - p_gt), a["id"]) for a in animals if a["class"] == species]
    best = min(cands, default=None)
    return int(best[1]) if best is not None and best[0] <= MATCH_RADIUS_M else None


def _rebuild(seq: Path, true_id: int, out: Path, rel: str, budget_s: float, reporter):
    from hybrid_vio.reconstruct.pipeline import reconstruct
    from hybrid_vio.splat.train import TrainConfig

    cfg = TrainConfig(iters=100000, time_budget_s=budget_s)
    m = reconstruct(seq, true_id, None, out, cfg, log=reporter.detail)
    morph = json.loads((out / "morphometrics.json").read_text())
    rel_err = morph.get("rel_error", {})
    rows = tuple((k, float(morph[k]), rel_err.get(k)) for k in ("length_m", "width_m", "height_m", "volume_m3") if k in morph)
    renders = sorted((out / "heldout").glob("*_render.png"))
    fig = Figure(f"{rel}/heldout/{renders[0].name}", "A held-out view rendered from the Gaussians.") if renders else None
    return float(m["psnr_db_mean"]), rows, fig, morph.get("error", "")


def specimens_stage(seq: Path, run_dir: Path, out: Path, n: int, budget_s: float, reporter) -> SpecimensResult | NotRun:
    if n <= 0:
        return NotRun("not asked: --reconstruct N rebuilds the N animals the census saw most often.")
    if not (run_dir / "animals.csv").is_file():
        return NotRun(f"--reconstruct {n} was asked, but the run made no census (census.enabled).")
    if not (seq / "sim.json").is_file():
        return NotRun(
            f"--reconstruct {n} was asked; the reconstruction needs a simulated sequence today "
            "(the simulator's poses and depth, docs/reconstruction.md)."
        )
    counted, ids = _census_animals(run_dir)
    rows = []
    for i in np.argsort(-counted.observations, kind="stable")[:n]:
        species, obs = str(counted.species[i]), int(counted.observations[i])
        true_id = _true_match(seq, run_dir, species, counted.p_w[i])
        base = dict(census_id=int(ids[i]), species=species, observations=obs, true_id=true_id)
        if true_id is None:
            rows.append(SpecimenRow(**base, psnr_db=None, morph=(), render=None, note=f"no true {species} within {MATCH_RADIUS_M} m of it"))
            continue
        rel = f"specimens/animal_{int(ids[i])}"
        reporter.write(f"[survey] reconstructing census animal {int(ids[i])} ({species}, true id {true_id})")
        try:
            psnr, morph, fig, err = _rebuild(seq, true_id, out / rel, rel, budget_s, reporter)
        except InputError as exc:
            rows.append(SpecimenRow(**base, psnr_db=None, morph=(), render=None, note=str(exc)))
            continue
        rows.append(SpecimenRow(**base, psnr_db=psnr, morph=morph, render=fig, note=err))
    return SpecimensResult(tuple(rows), budget_s)
