"""hvio simulate --bag: the simulated sequence also as an AQUALOC-style ROS 1 bag."""

from __future__ import annotations

import numpy as np

from hybrid_vio.cli.main import main
from hybrid_vio.data.messages import ImuSample
from hybrid_vio.io.asl import AslSequence
from hybrid_vio.io.open_sequence import open_sequence


def test_simulate_writes_a_bag_that_reads_back(tmp_path, capsys):
    out = tmp_path / "seq"
    assert (
        main(
            [
                "simulate",
                "--scene",
                "harbor_turbid",
                "--short",
                "--duration",
                "0.5",
                "--scale",
                "0.25",
                "--no-depth",
                "--out",
                str(out),
                "--bag",
                "aqualoc",
            ]
        )
        == 0
    )
    bag = tmp_path / "seq.bag"
    assert bag.exists()
    asl_imu = [m for m in AslSequence(out).iter_messages() if isinstance(m, ImuSample)]
    bag_imu = [m for m in open_sequence(bag, topic_map="aqualoc").iter_messages() if isinstance(m, ImuSample)]
    assert len(bag_imu) == len(asl_imu) > 50
    np.testing.assert_allclose([m.accel_b_mps2 for m in bag_imu], [m.accel_b_mps2 for m in asl_imu])
