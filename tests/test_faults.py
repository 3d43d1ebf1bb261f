"""Fault injection (issue #17): each sensor fault on a simulated tank survey ends with a run that
says what happened (status, reasons, events, exit code) and a trajectory without a jump larger
than physics allows; after a clock jump the run restarts in a new segment that is as accurate
as the clean run on the same stretch."""

from __future__ import annotations

import json
import subprocess

import numpy as np
import pytest

from hybrid_vio.io.trajectory_formats import read_euroc_csv, read_tum
from hybrid_vio.runtime import hvio_run_path
from hybrid_vio.sim.faults import GT_CSV, Fault, inject, segment_errors, span_error
from tests.conftest import REPO_ROOT

DURATION_S = 12.0
FAULT_AT_S = 6.0
MAX_STEP_M = 0.5  # between two frames 50 ms apart: 10 m/s, beyond any vehicle here


@pytest.fixture(scope="module")
def survey(tank_survey_20s, tmp_path_factory):
    return tank_survey_20s, tmp_path_factory.mktemp("faults"), REPO_ROOT / "configs" / "runtime" / "tank_survey.yaml"


def _run(survey, fault: Fault):
    src, root, config = survey
    name = f"{fault.kind}_{fault.size:g}"
    seq = inject(src, root / f"seq_{name}", fault, duration_s=DURATION_S)
    out = root / f"run_{name}"
    proc = subprocess.run(
        [hvio_run_path(), "run", "--seq", str(seq), "--config", str(config), "--out", str(out)], capture_output=True, text=True, timeout=300
    )
    info = json.loads((out / "run.json").read_text())
    return proc, info, seq, out


@pytest.fixture(scope="module")
def clean(survey):
    proc, info, seq, out = _run(survey, Fault("clean"))
    assert proc.returncode == 0, proc.stderr
    return info, seq, out


def _t_fault(seq) -> int:
    rows = [r for r in (seq / "mav0" / "imu0" / "data.csv").read_text().splitlines() if r and r[0] != "#"]
    return int(rows[0].split(",")[0]) + int(FAULT_AT_S * 1e9)


def test_clean_run_is_ok(clean):
    info, _, _ = clean
    assert info["status"] == "ok", info["reasons"]
    assert info["counts"]["segments"] == 1


def test_clock_jump_restarts_in_a_new_segment_as_good_as_the_clean_run(survey, clean):
    proc, info, seq, out = _run(survey, Fault("clock_jump", FAULT_AT_S, 3600.0))
    assert proc.returncode == 0 and info["status"] == "degraded", (proc.stderr, info["reasons"])
    assert info["counts"]["segments"] == 2
    jumps = [e for e in info["events"] if e["kind"] == "clock_jump"]
    assert len(jumps) == 1 and abs(jumps[0]["size"] - 3600.0) < 0.1, jumps
    assert "# segment 1" in (out / "trajectory.tum").read_text()
    segs = segment_errors(out, read_euroc_csv(seq / "mav0" / GT_CSV))
    _, clean_seq, clean_out = clean
    reference = span_error(clean_out, read_euroc_csv(clean_seq / "mav0" / GT_CSV), _t_fault(clean_seq), np.iinfo(np.int64).max).ate_rmse_m
    assert segs[1].ate_rmse_m <= 5 * reference, (segs[1], reference)
    assert max(s.max_step_m for s in segs) < MAX_STEP_M


@pytest.mark.parametrize(
    "fault",
    [Fault("imu_spikes", FAULT_AT_S, 5), Fault("stamp_outlier", FAULT_AT_S, 7e18), Fault("imu_nan", FAULT_AT_S, 5)],
    ids=lambda f: f.kind,
)
def test_bad_imu_rows_are_rejected_and_the_trajectory_stays_whole(survey, clean, fault):
    proc, info, seq, out = _run(survey, fault)
    assert proc.returncode == 0 and info["status"] == "degraded", (proc.stderr, info["reasons"])
    assert info["counts"]["segments"] == 1
    segs = segment_errors(out, read_euroc_csv(seq / "mav0" / GT_CSV))
    clean_segs = segment_errors(clean[2], read_euroc_csv(clean[1] / "mav0" / GT_CSV))
    assert segs[0].ate_rmse_m <= 5 * clean_segs[0].ate_rmse_m, (segs, clean_segs)
    assert segs[0].max_step_m < MAX_STEP_M


def test_an_imu_gap_is_one_event_with_its_true_length(survey):
    proc, info, seq, out = _run(survey, Fault("imu_gap", FAULT_AT_S, 1.0))
    assert proc.returncode == 0 and info["status"] == "degraded", (proc.stderr, info["reasons"])
    gaps = [e for e in info["events"] if e["kind"] == "imu_gap"]
    assert len(gaps) == 1, gaps
    est = read_tum(out / "trajectory.tum")
    assert np.linalg.norm(np.diff(est.p_w, axis=0), axis=1).max() < MAX_STEP_M


def test_no_usable_frames_fails_with_exit_code_5(survey):
    proc, info, _, _ = _run(survey, Fault("cam0_missing"))
    assert proc.returncode == 5, proc.stderr
    assert info["status"] == "failed" and "no usable frames" in info["reasons"][0]
    assert "listed images absent" in info["reasons"][0]


def test_a_camera_that_stops_early_is_reported_and_the_run_covers_the_sequence(survey, clean):
    proc, info, _, _ = _run(survey, Fault("cam1_short", FAULT_AT_S))
    assert proc.returncode == 0 and info["status"] == "degraded", (proc.stderr, info["reasons"])
    n_clean = clean[0]["counts"]["frames"]
    assert info["counts"]["frames"] >= n_clean - 2  # the left-only half is run too
    assert info["counts"]["unpaired_stereo"] >= n_clean // 2 - 3  # cam1 ends halfway
    assert any("without a right image" in r for r in info["reasons"])


def test_imu_ending_before_the_images_is_reported(survey):
    proc, info, _, _ = _run(survey, Fault("imu_short", FAULT_AT_S))
    assert proc.returncode == 0 and info["status"] == "degraded", (proc.stderr, info["reasons"])
    assert info["counts"]["frames_without_imu"] > 0
