"""Acceptance 1: the real EuRoC V1_01 micro fixture through open_sequence, and its calibration
through `hvio calib import` into a strict rig YAML."""

from __future__ import annotations

import numpy as np
import pytest

from hybrid_vio.cli.main import main
from hybrid_vio.data.messages import ImuSample, StereoFrame
from hybrid_vio.data.sequence import Sequence
from hybrid_vio.errors import ConfigError
from hybrid_vio.io import open_sequence
from hybrid_vio.io.rig_yaml import load_rig, rig_to_mapping


def test_open_sequence_reads_the_real_fixture(euroc_micro):
    seq = open_sequence(euroc_micro)
    assert isinstance(seq, Sequence)
    cam0, cam1 = seq.rig.cameras
    assert (cam0.fx, cam0.fy, cam0.cx, cam0.cy) == (458.654, 457.296, 367.215, 248.375)
    assert (cam1.fx, cam1.fy, cam1.cx, cam1.cy) == (457.587, 456.134, 379.999, 255.238)
    assert cam1.distortion == (-0.28368365, 0.07451284, -0.00010473, -3.555907e-05)
    assert cam1.T_b_c[1, 3] == pytest.approx(0.0453689425024)
    assert seq.rig.imu.accel_random_walk == pytest.approx(3.0e-3)
    assert seq.rig.T_c0_c1()[0, 3] == pytest.approx(0.110, abs=0.002)  # EuRoC's 11 cm baseline
    n_imu = sum(1 for line in (euroc_micro / "mav0/imu0/data.csv").read_text().splitlines() if line and not line.startswith("#"))
    counts = {"imu": 0, "frames": 0}
    last = -1
    for m in seq.iter_messages():
        assert m.t_ns >= last
        last = m.t_ns
        if isinstance(m, ImuSample):
            counts["imu"] += 1
        else:
            assert isinstance(m, StereoFrame) and m.left.shape == (480, 752)
            counts["frames"] += 1
    assert counts == {"imu": n_imu, "frames": 45}
    assert seq.report.total() == 0 and seq.groundtruth is None  # the micro copy has no GT data.csv


def test_calib_import_writes_a_strict_rig_yaml(euroc_micro, tmp_path, capsys):
    out = tmp_path / "rig.yaml"
    assert main(["calib", "import", "--euroc", str(euroc_micro), "--out", str(out), "--name", "euroc"]) == 0
    rig = load_rig(out)
    ref = open_sequence(euroc_micro).rig
    assert rig.name == "euroc"
    assert rig_to_mapping(rig)["cameras"] == rig_to_mapping(ref)["cameras"]  # exact, not approximately
    np.testing.assert_array_equal(rig.cameras[1].T_b_c, ref.cameras[1].T_b_c)
    bad = tmp_path / "bad.yaml"
    bad.write_text(out.read_text().replace("rate_hz: 200.0", "rate_hz: 200.0\n  rate_hz_typo: 1.0"))
    with pytest.raises(ConfigError, match="unknown key 'imu.rate_hz_typo'"):
        load_rig(bad)
