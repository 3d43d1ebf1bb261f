"""Acceptance 2: fixtures in the AQUALOC bag, AQUALOC raw, HAUD bag and MCAP layouts read back to
the messages written; ASL -> MCAP -> ASL is lossless."""

from __future__ import annotations

import filecmp

import numpy as np
import pytest
from io_synth import mono_rig, stereo_rig, streams, write_all, write_aqualoc_raw, write_colmap, write_kalibr

from hybrid_vio.data.messages import ImuSample, MonoFrame, PressureSample, StereoFrame
from hybrid_vio.io import open_sequence
from hybrid_vio.io.aqualoc import AqualocBag, AqualocRaw
from hybrid_vio.io.asl import AslWriter
from hybrid_vio.io.convert import convert
from hybrid_vio.io.rig_yaml import rig_to_mapping
from hybrid_vio.io.ros_sequence import RosSequence
from hybrid_vio.io.ros_writer import bag_writer, mcap_writer
from hybrid_vio.io.topic_map import load_topic_map


def assert_same_imu(a, b):
    assert len(a) == len(b)
    for x, y in zip(a, b):
        assert x.t_ns == y.t_ns
        np.testing.assert_array_equal(x.gyro_b_radps, y.gyro_b_radps)
        np.testing.assert_array_equal(x.accel_b_mps2, y.accel_b_mps2)


def assert_same_frames(a, b):
    assert len(a) == len(b)
    for x, y in zip(a, b):
        assert type(x) is type(y) and x.t_ns == y.t_ns
        if isinstance(x, MonoFrame):
            np.testing.assert_array_equal(x.image, y.image)
        else:
            np.testing.assert_array_equal(x.left, y.left)
            np.testing.assert_array_equal(x.right, y.right)


def assert_same_cameras(r1, r2, exact=True):
    for c1, c2 in zip(r1.cameras, r2.cameras, strict=True):
        assert (c1.width, c1.height, c1.distortion_model, c1.time_offset_ns) == (
            c2.width,
            c2.height,
            c2.distortion_model,
            c2.time_offset_ns,
        )
        np.testing.assert_allclose([c1.fx, c1.fy, c1.cx, c1.cy], [c2.fx, c2.fy, c2.cx, c2.cy], rtol=0, atol=0 if exact else 1e-12)
        np.testing.assert_allclose(c1.distortion, c2.distortion, atol=0 if exact else 1e-15)
        np.testing.assert_allclose(c1.T_b_c, c2.T_b_c, atol=0 if exact else 1e-12)


def aqualoc_site(tmp_path, rig, imu, frames, pressure):
    site = tmp_path / "Harbor_sites_sequences"
    camchain, noises = write_kalibr(site / "harbor_calibration_files", "harbor", rig)
    bag = site / "harbor_sequence_01.bag"
    with bag_writer(bag, rig, load_topic_map("aqualoc"), write_rig=False) as w:
        write_all(w, imu, frames, pressure)
    return site, bag


def test_aqualoc_bag_reads_back(tmp_path):
    rig = mono_rig()
    imu, frames, pressure, _ = streams(rig)
    site, bag = aqualoc_site(tmp_path, rig, imu, frames, pressure)
    p, q = write_colmap(site / "harbor_groundtruth_files" / "new_harbor_colmap_traj_sequence_01.txt", [5, 0, 12])
    seq = open_sequence(bag)
    assert isinstance(seq, AqualocBag)
    assert_same_cameras(seq.rig, rig, exact=False)  # Kalibr stores T_cam_imu: inverted twice
    assert seq.rig.cameras[0].time_offset_ns == -40_000_000
    assert seq.rig.imu == rig.imu
    assert_same_imu(list(seq.iter_imu()), imu)
    assert_same_frames(list(seq.iter_frames()), frames)  # stamps back on the IMU clock: offset applied once
    back = list(seq.iter_pressure())
    assert [(s.t_ns, s.pressure_pa, s.depth_m) for s in back] == [(s.t_ns, s.pressure_pa, s.depth_m) for s in pressure]
    gt = seq.groundtruth
    assert gt.frame == "c0"
    np.testing.assert_array_equal(gt.t_ns, [frames[0].t_ns, frames[5].t_ns, frames[12].t_ns])
    np.testing.assert_allclose(gt.p_w, p[[1, 0, 2]])
    msgs = list(seq.iter_messages())
    assert [m.t_ns for m in msgs] == sorted(m.t_ns for m in msgs)
    assert len(msgs) == len(imu) + len(frames) + len(pressure)


@pytest.mark.parametrize("site", ["harbor", "archaeo"])
def test_aqualoc_raw_reads_back(tmp_path, site):
    rig = mono_rig(offset_ns=-54_000_000 if site == "archaeo" else -40_000_000)
    imu, frames, pressure, _ = streams(rig, seconds=0.5)
    top = tmp_path / ("Harbor_sites_sequences" if site == "harbor" else "Archaeological_site_sequences")
    write_kalibr(top / f"{site}_calibration_files", site, rig)
    raw = write_aqualoc_raw(top / f"{site}_sequence_2_raw_data", site, 2, rig, imu, frames, pressure)
    write_colmap(top / f"{site}_groundtruth_files" / f"new_{site}_colmap_traj_sequence_02.txt", [0, 3, 9])
    seq = open_sequence(raw)
    assert isinstance(seq, AqualocRaw) and seq.site == site
    assert_same_imu(list(seq.iter_imu()), imu)
    assert_same_frames(list(seq.iter_frames()), frames)
    depth = [s.depth_m for s in seq.iter_pressure()]
    assert depth == ([s.depth_m for s in pressure] if site == "harbor" else [])
    np.testing.assert_array_equal(seq.groundtruth.t_ns, [frames[i].t_ns for i in (0, 3, 9)])


def test_haud_bag_reads_back_with_rig_from_camera_info(tmp_path):
    rig = stereo_rig(baseline_m=0.12)
    imu, frames, _, gt = streams(rig, seconds=0.5)
    bag = tmp_path / "haud_pool_01.bag"
    with bag_writer(bag, rig, load_topic_map("haud"), write_rig=False) as w:
        write_all(w, imu, frames, [], gt)
    seq = open_sequence(bag)
    assert isinstance(seq, RosSequence) and seq.topic_map.name == "haud"
    assert_same_cameras(seq.rig, rig, exact=False)  # from camera_info + configs/datasets/haud.yaml T_b_c0
    np.testing.assert_allclose(seq.rig.T_c0_c1()[:3, 3], [0.12, 0, 0], atol=1e-12)
    assert seq.rig.imu.rate_hz == 400.0
    assert_same_imu(list(seq.iter_imu()), imu)
    assert_same_frames(list(seq.iter_frames()), frames)
    np.testing.assert_array_equal(seq.groundtruth.t_ns, gt.t_ns)
    np.testing.assert_allclose(seq.groundtruth.p_w, gt.p_w, rtol=0, atol=0)


@pytest.mark.parametrize("ros_version", [2, 1])
def test_mcap_reads_back(tmp_path, ros_version):
    rig = mono_rig()
    imu, frames, pressure, gt = streams(rig, seconds=0.5)
    path = tmp_path / "dive.mcap"
    with mcap_writer(path, rig, ros_version=ros_version) as w:
        write_all(w, imu, frames, pressure, gt)
    seq = open_sequence(path)
    assert rig_to_mapping(seq.rig) == rig_to_mapping(rig)  # embedded rig: exact
    assert_same_imu(list(seq.iter_imu()), imu)
    assert_same_frames(list(seq.iter_frames()), frames)
    assert [(s.t_ns, s.pressure_pa, s.depth_m) for s in seq.iter_pressure()] == [(s.t_ns, s.pressure_pa, s.depth_m) for s in pressure]
    np.testing.assert_array_equal(seq.groundtruth.q_w_xyzw, gt.q_w_xyzw)


def test_mcap_schemas_decode_with_the_reference_ros2_decoder(tmp_path):
    """What Foxglove relies on: ros2msg schemas + CDR that mcap-ros2-support's own decoder reads."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    rig = stereo_rig()
    imu, frames, _, gt = streams(rig, seconds=0.2)
    path = tmp_path / "x.mcap"
    with mcap_writer(path, rig) as w:
        write_all(w, imu, frames, [], gt)
    seen = {}
    with path.open("rb") as f:
        for schema, channel, _, msg in make_reader(f, decoder_factories=[DecoderFactory()]).iter_decoded_messages():
            seen.setdefault(channel.topic, (schema.name, msg))
    assert seen["/imu0"][0] == "sensor_msgs/msg/Imu"
    assert seen["/imu0"][1].angular_velocity.x == imu[0].gyro_b_radps[0]
    assert seen["/cam1/image"][0] == "sensor_msgs/msg/CompressedImage" and seen["/cam1/image"][1].format == "png"
    assert seen["/groundtruth/pose"][0] == "geometry_msgs/msg/PoseStamped"
    assert seen["/cam0/camera_info"][1].k[0] == rig.cameras[0].fx


def test_foreign_mcap_with_kalibr_calibration(tmp_path):
    """A vehicle's own recording: no embedded rig, topics found by type, calibration from Kalibr."""
    import dataclasses

    from hybrid_vio.io.topic_map import CameraTopics, default_topic_map

    rig = stereo_rig()
    imu, frames, _, _ = streams(rig, seconds=0.2)
    tm = dataclasses.replace(
        default_topic_map(2, False, False),
        cameras=[CameraTopics("/stereo/left/image_raw/compressed"), CameraTopics("/stereo/right/image_raw/compressed")],
        imu="/vehicle/imu",
    )
    path = tmp_path / "own.mcap"
    with mcap_writer(path, rig, tm, write_rig=False) as w:
        write_all(w, imu, frames, [])
    cal = write_kalibr(tmp_path / "cal", "own", rig)
    seq = open_sequence(path, calib=cal)
    assert seq.topic_map.name == "auto" and seq.topic_map.imu == "/vehicle/imu"
    assert_same_cameras(seq.rig, rig, exact=False)
    assert_same_frames(list(seq.iter_frames()), frames)


def test_asl_mcap_asl_is_lossless(tmp_path):
    rig = mono_rig()
    imu, frames, pressure, gt = streams(rig, seconds=0.5)
    src = tmp_path / "src"
    with AslWriter(src, rig) as w:
        write_all(w, imu, frames, pressure, gt)
    convert(open_sequence(src), tmp_path / "x.mcap", "mcap")
    convert(open_sequence(tmp_path / "x.mcap"), tmp_path / "back", "asl")
    a, b = src / "mav0", tmp_path / "back" / "mav0"
    names = sorted(p.name for p in (a / "cam0" / "data").iterdir())
    assert names and names == sorted(p.name for p in (b / "cam0" / "data").iterdir())
    _, mismatch, errors = filecmp.cmpfiles(a / "cam0" / "data", b / "cam0" / "data", names, shallow=False)
    assert not mismatch and not errors  # images byte-identical
    for rel in (
        "imu0/data.csv",
        "cam0/data.csv",
        "pressure0/data.csv",
        "state_groundtruth_estimate0/data.csv",
        "cam0/sensor.yaml",
        "imu0/sensor.yaml",
    ):
        assert (a / rel).read_bytes() == (b / rel).read_bytes(), rel


def test_real_euroc_asl_mcap_asl_is_lossless(euroc_micro, tmp_path):
    convert(open_sequence(euroc_micro), tmp_path / "e.mcap", "mcap")
    convert(open_sequence(tmp_path / "e.mcap"), tmp_path / "back", "asl")
    a, b = euroc_micro / "mav0", tmp_path / "back" / "mav0"
    for cam in ("cam0", "cam1"):
        names = sorted(p.name for p in (a / cam / "data").iterdir())
        _, mismatch, errors = filecmp.cmpfiles(a / cam / "data", b / cam / "data", names, shallow=False)
        assert len(names) == 45 and not mismatch and not errors
    assert rig_to_mapping(open_sequence(euroc_micro).rig) == rig_to_mapping(open_sequence(tmp_path / "back").rig)
    imu_a = np.loadtxt(a / "imu0" / "data.csv", delimiter=",", dtype=str, skiprows=1)
    imu_b = np.loadtxt(b / "imu0" / "data.csv", delimiter=",", dtype=str, skiprows=1)
    np.testing.assert_array_equal(imu_a[:, 0], imu_b[:, 0])  # stamps
    np.testing.assert_array_equal(imu_a[:, 1:].astype(float), imu_b[:, 1:].astype(float))  # same doubles


def test_convert_to_aqualoc_like_bag_and_back(tmp_path):
    rig = mono_rig()
    imu, frames, pressure, _ = streams(rig, seconds=0.3)
    src = tmp_path / "src"
    with AslWriter(src, rig) as w:
        write_all(w, imu, frames, pressure)
    convert(open_sequence(src), tmp_path / "x.bag", "bag")
    seq = open_sequence(tmp_path / "x.bag")
    assert rig_to_mapping(seq.rig) == rig_to_mapping(rig)
    assert_same_frames(list(seq.iter_frames()), frames)
    assert isinstance(next(seq.iter_messages()), (ImuSample, PressureSample, MonoFrame, StereoFrame))


def test_aqualoc_bag_to_asl_keeps_depth_and_moves_groundtruth_to_the_body(tmp_path):
    rig = mono_rig()
    imu, frames, pressure, _ = streams(rig, seconds=0.3)
    site, bag = aqualoc_site(tmp_path, rig, imu, frames, pressure)
    write_colmap(site / "harbor_groundtruth_files" / "new_harbor_colmap_traj_sequence_01.txt", [1, 4])
    src = open_sequence(bag)
    convert(src, tmp_path / "asl", "asl")
    out = open_sequence(tmp_path / "asl")
    assert [s.depth_m for s in out.iter_pressure()] == [s.depth_m for s in pressure]
    T_w_c = src.groundtruth.matrices()
    T_w_b = out.groundtruth.matrices()
    np.testing.assert_allclose(T_w_b, T_w_c @ np.linalg.inv(src.rig.cameras[0].T_b_c), atol=1e-9)
    assert out.groundtruth.frame == "b"
    np.testing.assert_array_equal(out.groundtruth.t_ns, [frames[1].t_ns, frames[4].t_ns])


def test_convert_to_the_aqualoc_layout_reads_back_without_kalibr_files(tmp_path):
    from hybrid_vio.cli.main import main

    rig = mono_rig()
    imu, frames, pressure, _ = streams(rig, seconds=0.3)
    with AslWriter(tmp_path / "src", rig) as w:
        write_all(w, imu, frames, pressure)
    dst = tmp_path / "harbor_sequence_07.bag"
    assert main(["convert", str(tmp_path / "src"), str(dst), "--to", "bag", "--out-topic-map", "aqualoc", "--no-progress"]) == 0
    seq = open_sequence(dst)
    assert isinstance(seq, AqualocBag) and rig_to_mapping(seq.rig) == rig_to_mapping(rig)
    assert seq.container.topics["/camera/image_raw"] == "sensor_msgs/msg/Image"  # raw mono8, as published
    assert_same_frames(list(seq.iter_frames()), frames)
    assert [s.depth_m for s in seq.iter_pressure()] == [s.depth_m for s in pressure]
