"""ASL / EuRoC folders: the real fixture loads; writer -> reader is lossless."""

from __future__ import annotations

import numpy as np
import pytest

from hybrid_vio.data.messages import ImuSample, StereoFrame
from hybrid_vio.errors import InputError
from hybrid_vio.io.asl import AslSequence, AslWriter


def test_real_euroc_micro_loads(euroc_micro):
    seq = AslSequence(euroc_micro)
    cam0, cam1 = seq.rig.cameras
    assert (cam0.width, cam0.height) == (752, 480)
    assert cam0.fx == pytest.approx(458.654) and cam1.cx == pytest.approx(379.999)
    assert cam0.distortion == pytest.approx((-0.28340811, 0.07395907, 0.00019359, 1.76187114e-05))
    assert cam0.T_b_c[0, 3] == pytest.approx(-0.0216401454975)
    assert seq.rig.imu.gyro_noise_density == pytest.approx(1.6968e-4)
    frames = list(seq.iter_frames())
    assert len(frames) == 45 and all(isinstance(f, StereoFrame) for f in frames)
    n_rows = sum(1 for line in (euroc_micro / "mav0/imu0/data.csv").read_text().splitlines() if line and not line.startswith("#"))
    assert sum(1 for _ in seq.iter_imu()) == n_rows


def test_round_trip_is_lossless(euroc_micro, tmp_path):
    seq = AslSequence(euroc_micro)
    out = tmp_path / "copy"
    with AslWriter(out, seq.rig) as w:
        for i, m in enumerate(seq.iter_messages()):
            if isinstance(m, ImuSample):
                w.write_imu(m)
            else:
                w.write_frame(m)
            if i > 4000:
                break
    back = AslSequence(out)
    for a, b in zip(seq.iter_imu(), back.iter_imu()):
        assert a.t_ns == b.t_ns and np.array_equal(a.gyro_b_radps, b.gyro_b_radps)
    for a, b in zip(seq.iter_frames(), back.iter_frames()):
        assert a.t_ns == b.t_ns and np.array_equal(a.left, b.left) and np.array_equal(a.right, b.right)
    for ca, cb in zip(seq.rig.cameras, back.rig.cameras):
        np.testing.assert_array_equal(ca.T_b_c, cb.T_b_c)
        assert ca.distortion == cb.distortion


def test_failed_write_leaves_nothing(euroc_micro, tmp_path):
    seq = AslSequence(euroc_micro)
    out = tmp_path / "partial"
    with pytest.raises(InputError, match="not after"):
        with AslWriter(out, seq.rig) as w:
            s = next(seq.iter_imu())
            w.write_imu(s)
            w.write_imu(s)  # duplicated stamp
    assert not out.exists()
    assert not list(tmp_path.iterdir())
