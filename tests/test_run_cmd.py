"""hvio run: the C++ pipeline from the command line, its run folder, and bad input."""

from __future__ import annotations

import json

from hybrid_vio.cli.main import main
from hybrid_vio.eval.evaluate import EvalOptions
from hybrid_vio.eval.suite import evaluate_suite


def test_run_folder_on_real_euroc(euroc_micro, repo_root, tmp_path, capsys):
    out = tmp_path / "runs" / "hvio" / "V101" / "run_0"
    code = main(["run", "--seq", str(euroc_micro), "--config", str(repo_root / "configs/runtime/euroc.yaml"), "--out", str(out)])
    assert code == 0
    printed = json.loads(capsys.readouterr().out)
    assert printed["counts"]["frames"] == 45
    for name in ("trajectory.tum", "keyframes.tum", "landmarks.ply", "timing.csv", "run.json", "run.mcap"):
        assert (out / name).stat().st_size > 0, name
    run = json.loads((out / "run.json").read_text())
    assert run["config"]["name"] == "euroc" and run["versions"]["gtsam"].startswith("4.")
    assert len((out / "timing.csv").read_text().splitlines()) == 46  # header + every frame
    # The suite reads what hvio run wrote (ground truth: the sequence's TUM file by name).
    gt_root = tmp_path / "gt"
    gt_root.mkdir()
    (gt_root / "V101.tum").write_text((euroc_micro / "V101_groundtruth_tum.txt").read_text())
    res = evaluate_suite(tmp_path / "runs", gt_root, EvalOptions(align="se3", rpe_deltas=()))
    (r,) = res.runs
    assert r.failure is None and r.evaluation.ate.trans.rmse < 0.05


def test_bad_config_stops_before_running(euroc_micro, repo_root, tmp_path, capsys):
    bad = tmp_path / "bad.yaml"
    bad.write_text(f"base: {repo_root / 'configs/runtime/euroc.yaml'}\nestimator:\n  huber_k: -1\n")
    out = tmp_path / "run"
    assert main(["run", "--seq", str(euroc_micro), "--config", str(bad), "--out", str(out)]) == 3
    assert "huber_k" in capsys.readouterr().err
    assert not out.exists()


def test_not_a_sequence_is_an_input_error(tmp_path, repo_root, capsys):
    assert (
        main(["run", "--seq", str(tmp_path), "--config", str(repo_root / "configs/runtime/euroc.yaml"), "--out", str(tmp_path / "r")]) == 1
    )
    assert "neither ASL/EuRoC" in capsys.readouterr().err


def _mono_copy(euroc_micro, tmp_path):
    """The real sequence without its right camera: hvio run treats it as mono."""
    src, dst = euroc_micro / "mav0", tmp_path / "mono" / "mav0"
    dst.mkdir(parents=True)
    (dst / "body.yaml").write_bytes((src / "body.yaml").read_bytes())
    (dst / "cam0").symlink_to(src / "cam0")
    (dst / "imu0").symlink_to(src / "imu0")
    return dst.parent


def test_mono_start_up_window_loses_no_frame(euroc_micro, repo_root, tmp_path, capsys):
    """The frames the mono alignment window holds back are written once it has decided, or at the
    end of a sequence shorter than the window: the trajectory has the same frames as a run that
    starts at once, and run.json says how it went."""
    seq = _mono_copy(euroc_micro, tmp_path)
    euroc = repo_root / "configs/runtime/euroc.yaml"
    rows = {}
    for window in ("0.0", "1.0", "5.0"):
        cfg = tmp_path / f"mono_{window}.yaml"
        cfg.write_text(f"base: {euroc}\nestimator:\n  mono_init_window_s: {window}\n")
        out = tmp_path / f"run_{window}"
        assert main(["run", "--seq", str(seq), "--config", str(cfg), "--out", str(out)]) == 0
        capsys.readouterr()
        run = json.loads((out / "run.json").read_text())
        assert run["mode"] == "mono"
        rows[window] = [r.split()[0] for r in (out / "trajectory.tum").read_text().splitlines() if not r.startswith("#")]
        kinds = [e["kind"] for e in run["events"]]
        if window == "0.0":
            assert not any(k.startswith("mono_alignment") for k in kinds)
        else:
            # 2.2 s of a nearly still platform: too little parallax, so the prior start, said so.
            assert kinds.count("mono_alignment_failed") == 1, run["events"]
    assert len(rows["0.0"]) > 30 and rows["1.0"] == rows["0.0"] and rows["5.0"] == rows["0.0"]
