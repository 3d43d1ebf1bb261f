"""Acceptance 3: `hvio eval suite` on two methods x three sequences: table numbers equal what
`hvio eval traj` gives for each run; failures are marked, not fatal; plots are written."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest

from hybrid_vio.cli.main import main
from hybrid_vio.eval.perturb import Perturbation, lissajous, perturb
from hybrid_vio.io.trajectory_formats import write_tum

SEQS = ("seq_asl", "seq_tum", "seq_csv")


def _euroc_csv(path, tr):
    q = np.roll(tr.q_w_xyzw, 1, axis=1)
    rows = [f"{t},{p[0]:.9f},{p[1]:.9f},{p[2]:.9f},{a[0]:.9f},{a[1]:.9f},{a[2]:.9f},{a[3]:.9f}" for t, p, a in zip(tr.t_ns, tr.p_w, q)]
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("#timestamp [ns],p_x,p_y,p_z,q_w,q_x,q_y,q_z\n" + "\n".join(rows) + "\n")


@pytest.fixture
def suite(tmp_path):
    gt_root, runs = tmp_path / "gt", tmp_path / "runs"
    gts = {s: lissajous(400 + 100 * k, 20.0, seed=k, source=s) for k, s in enumerate(SEQS)}
    _euroc_csv(gt_root / "seq_asl" / "mav0" / "state_groundtruth_estimate0" / "data.csv", gts["seq_asl"])
    write_tum(gt_root / "seq_tum.tum", gts["seq_tum"])
    _euroc_csv(gt_root / "seq_csv.csv", gts["seq_csv"])
    expected_runs = {}
    for mi, method in enumerate(("vio_a", "vio_b")):
        for si, seq in enumerate(SEQS):
            for k in range(2):
                d = runs / method / seq / f"run_{k}"
                d.mkdir(parents=True)
                status = "ok"
                if method == "vio_b" and seq == "seq_tum" and k == 1:
                    status = "failed"  # the runtime said so: no trajectory is read
                (d / "run.json").write_text(json.dumps({"status": status, "error": "tracking lost" if status != "ok" else None}))
                if method == "vio_a" and seq == "seq_csv" and k == 0:
                    continue  # crashed before writing a trajectory
                pert = Perturbation(
                    position_noise_m=0.01 * (mi + 1),
                    drift_m_per_s=(0.002 * (k + 1), 0, 0),
                    rotvec_rad=(0, 0, 0.3 * si),
                    seed=100 * mi + 10 * si + k,
                )
                write_tum(d / "trajectory.tum", perturb(gts[seq], pert))
                (d / "timing.csv").write_text(
                    "t_ns,frontend_ms,backend_ms,total_ms\n" + "".join(f"{i},{8 + mi},{4},{12.5 + 2 * mi}\n" for i in range(50))
                )
                expected_runs[(method, seq, f"run_{k}")] = status
    return runs, gt_root, expected_runs


def test_suite_table_matches_eval_traj(tmp_path, suite, capsys):
    runs, gt_root, expected = suite
    out = tmp_path / "report"
    assert main(["eval", "suite", str(runs), "--gt-root", str(gt_root), "--out", str(out), "--rpe", "1f"]) == 0
    md = capsys.readouterr().out
    assert "alignment: se3" in md and "t_max_diff = 0.01 s" in md  # the header says how
    with open(out / "suite.csv") as f:
        lines = [line for line in f if not line.startswith("#")]
    rows = {(r["method"], r["sequence"]): r for r in csv.DictReader(lines)}
    assert len(rows) == 6
    for (method, seq), row in rows.items():
        gt = gt_root / {"seq_asl": "seq_asl", "seq_tum": "seq_tum.tum", "seq_csv": "seq_csv.csv"}[seq]
        per_run = []
        for k in range(2):
            if expected.get((method, seq, f"run_{k}")) != "ok":
                continue
            js = tmp_path / f"{method}_{seq}_{k}.json"
            assert (
                main(
                    [
                        "eval",
                        "traj",
                        "--gt",
                        str(gt),
                        "--est",
                        str(runs / method / seq / f"run_{k}" / "trajectory.tum"),
                        "--rpe",
                        "1f",
                        "--json",
                        str(js),
                    ]
                )
                == 0
            )
            per_run.append(json.loads(js.read_text()))
        capsys.readouterr()
        ate = [r["ate_trans_m"]["rmse"] for r in per_run]
        assert float(row["ate_rmse_m_mean"]) == pytest.approx(np.mean(ate), abs=2e-6)
        assert [float(x) for x in row["ate_rmse_m_runs"].split(";")] == pytest.approx(ate, abs=2e-6)
        assert float(row["rpe_trans_rmse_m_mean"]) == pytest.approx(np.mean([r["rpe"][0]["trans_m"]["rmse"] for r in per_run]), abs=2e-6)
        path = np.mean([r["gt_path_length_m"] for r in per_run])
        assert float(row["gt_path_length_m"]) == pytest.approx(path, abs=2e-6)
        assert float(row["ate_percent_of_path"]) == pytest.approx(100 * np.mean(ate) / path, abs=2e-5)
        assert float(row["rate_hz"]) == pytest.approx(1000 / (12.5 if method == "vio_a" else 14.5), rel=1e-6)
        assert int(row["runs"]) == 2 and int(row["failed"]) == 2 - len(per_run)
    assert "tracking lost" in rows[("vio_b", "seq_tum")]["failures"]
    assert "no trajectory.tum" in rows[("vio_a", "seq_csv")]["failures"]
    assert "(1/2 failed)" in (out / "suite.md").read_text()
    js = json.loads((out / "suite.json").read_text())
    assert js["header"]["alignment"] == "se3" and js["header"]["units"]["translation"] == "m"
    assert sum(r["failure"] is not None for r in js["runs"]) == 2 and len(js["runs"]) == 12
    for name in [f"top_{s}.png" for s in SEQS] + [f"ate_time_{s}.png" for s in SEQS] + ["ate_box.png"]:
        assert (out / "plots" / name).read_bytes()[:4] == b"\x89PNG", name


def test_missing_ground_truth_names_what_was_tried(tmp_path, suite, capsys):
    runs, gt_root, _ = suite
    (gt_root / "seq_tum.tum").unlink()
    assert main(["eval", "suite", str(runs), "--gt-root", str(gt_root), "--no-plots"]) == 1
    err = capsys.readouterr().err
    assert "no ground truth for sequence 'seq_tum'" in err and "seq_tum.tum" in err and "seq_tum.csv" in err


def test_empty_folder_is_refused(tmp_path, capsys):
    (tmp_path / "runs").mkdir()
    assert main(["eval", "suite", str(tmp_path / "runs"), "--gt-root", str(tmp_path)]) == 1
    assert "no run folders found" in capsys.readouterr().err


def test_unscorable_run_is_marked_failed(tmp_path, suite, capsys):
    runs, gt_root, _ = suite
    bad = runs / "vio_a" / "seq_tum" / "run_0" / "trajectory.tum"
    bad.write_text("# t x y z qx qy qz qw\n1.0 0 0 0 0 0 0 1\n2.0 0 0 0 0 0 0 1\n")  # clock far from the truth
    assert main(["eval", "suite", str(runs), "--gt-root", str(gt_root), "--no-plots", "--out", str(tmp_path / "o")]) == 0
    capsys.readouterr()
    js = json.loads((tmp_path / "o" / "suite.json").read_text())
    run = next(r for r in js["runs"] if r["method"] == "vio_a" and r["sequence"] == "seq_tum" and r["run"] == "run_0")
    assert run["failure"].startswith("not scorable: no matching timestamps")


def test_eval_plugins_are_discovered(tmp_path, monkeypatch, capsys):
    """A module hybrid_vio/cli/eval_<name>.py with register_eval(subparsers) joins `hvio eval`."""
    import hybrid_vio.cli as package

    plugin = tmp_path / "eval_zz_probe.py"
    plugin.write_text(
        "def register_eval(kinds):\n    p = kinds.add_parser('zz-probe', help='probe')\n    p.set_defaults(handler=lambda args: 7)\n"
    )
    monkeypatch.setattr(package, "__path__", [*package.__path__, str(tmp_path)])
    assert main(["eval", "zz-probe"]) == 7
