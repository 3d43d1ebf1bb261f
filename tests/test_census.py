"""The census's Python side (docs/census.md): matching counted to true animals (double counts,
misses, false positives), animals.csv checks, the crosshatch pattern of tank_revisit, and an
end-to-end run on the simulator's true boxes whose count and positions are scored."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from hybrid_vio.census.evaluate import _match_species
from hybrid_vio.census.run_files import ANIMALS_HEADER, read_animals_csv
from hybrid_vio.errors import InputError

REPO = Path(__file__).resolve().parents[1]


def test_matching_counts_doubles_misses_and_false_positives():
    true = np.array([[0.0, 0, 0], [1.0, 0, 0], [2.0, 0, 0]])
    counted = np.array([[0.02, 0, 0], [0.1, 0, 0], [1.03, 0, 0], [5.0, 0, 0]])  # a double at 0, 2 missed, one far
    m = _match_species(counted, true, 0.3)
    assert len(m["pairs"]) == 2
    assert (m["double_counts"], m["misses"], m["false_positives"]) == (1, 1, 1)
    assert max(m["errors"]) == pytest.approx(0.03)


def test_animals_csv_header_is_checked(tmp_path):
    bad = tmp_path / "animals.csv"
    bad.write_text("id,species,x,y\n")
    with pytest.raises(InputError, match="header must be"):
        read_animals_csv(bad)
    good = tmp_path / "good.csv"
    good.write_text(",".join(ANIMALS_HEADER) + "\n0,scallop,1,2,0.1,0.1,3,10,20,stereo\n")
    a = read_animals_csv(good)
    assert a.species.tolist() == ["scallop"] and a.p_w.tolist() == [[1.0, 2.0, 0.1]]
    good.write_text(",".join(ANIMALS_HEADER) + "\n0,scallop,1,2,0.1,0.1,3,10,20,guess\n")
    with pytest.raises(InputError, match="depth_method 'guess'"):
        read_animals_csv(good)


def test_crosshatch_crosses_its_lanes_at_right_angles():
    from hybrid_vio.sim.config import load_scene
    from hybrid_vio.sim.trajectory import survey_polyline

    scene = load_scene(str(REPO / "configs" / "bench" / "tank_revisit.yaml"))
    poly = survey_polyline(scene.trajectory, scene.seabed)
    seg = np.diff(poly, axis=0)
    along_x = np.abs(seg[:, 1]) < 1e-9
    along_y = np.abs(seg[:, 0]) < 1e-9
    assert along_x.sum() >= 3 and along_y.sum() >= 2
    lanes = np.flatnonzero(along_x)[: scene.trajectory.lanes]  # the lawn-mower's lanes come first
    first_cross = int(np.flatnonzero(along_y & (np.arange(len(seg)) > lanes[-1]))[0])
    x_cross = poly[first_cross, 0]
    ys = poly[lanes, 1]
    lo, hi = sorted(poly[first_cross : first_cross + 2, 1])
    assert poly[:, 0].min() < x_cross < poly[:, 0].max()
    assert lo < ys.min() and hi > ys.max(), "a cross lane spans every lane"


@pytest.mark.slow
def test_oracle_census_on_a_short_revisit(tmp_path):
    """6 s of tank_revisit at a third of the resolution, census on the true boxes: every seen
    animal counted once, within 10 cm (the bench measures the full-size scenes)."""
    seq, run = tmp_path / "seq", tmp_path / "run"
    py = [sys.executable, "-m", "hybrid_vio.cli.main"]
    subprocess.run(
        [*py, "simulate", "--scene", "tank_revisit", "--seed", "1", "--duration", "6", "--scale", "0.34", "--no-depth", "--out", str(seq)],
        check=True,
        cwd=REPO,
        stdout=subprocess.DEVNULL,
    )
    subprocess.run(
        [
            *py,
            "run",
            "--seq",
            str(seq),
            "--config",
            "configs/runtime/tank_revisit.yaml",
            "--out",
            str(run),
            "--oracle-boxes",
            "--set",
            "census.min_keyframe_interval_s=0",
            "--set",
            "census.min_box_px=4",
        ],
        check=True,
        cwd=REPO,
        stdout=subprocess.DEVNULL,
    )
    assert (run / "census_map.png").stat().st_size > 10_000
    out = tmp_path / "census_eval.json"
    subprocess.run(
        [*py, "eval", "census", "--run", str(run), "--gt", str(seq), "--oracle-boxes", "--json", str(out)],
        check=True,
        cwd=REPO,
        stdout=subprocess.DEVNULL,
    )
    r = json.loads(out.read_text())
    assert r["true"] >= 3
    assert r["double_counts"] == 0
    total_err = abs(r["counted"] - r["true"])
    assert total_err <= max(1, 0.2 * r["true"]), r["species"]
    assert r["position_rmse_m"] < 0.10
