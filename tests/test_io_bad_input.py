"""Acceptance 3: each bad input raises a typed error naming the file, the topic/column and the
value; conversion leaves nothing half-written; recoverable oddities are skipped and counted."""

from __future__ import annotations

import dataclasses
import warnings

import numpy as np
import pytest
from io_synth import T0, mono_rig, stereo_rig, streams, write_all, write_aqualoc_raw, write_colmap, write_kalibr

from hybrid_vio.cli.main import main
from hybrid_vio.data.encoded import EncodedImage
from hybrid_vio.data.messages import ImuSample
from hybrid_vio.errors import ConfigError, InputError
from hybrid_vio.io import open_sequence
from hybrid_vio.io import ros_msgs as rm
from hybrid_vio.io.asl import AslWriter
from hybrid_vio.io.ros_writer import bag_writer, mcap_writer
from hybrid_vio.io.rosbag1_io import Bag1Writer
from hybrid_vio.io.topic_map import load_topic_map

AQ = load_topic_map("aqualoc")
# the hand-made bags below lack the optional AQUALOC topics on purpose
pytestmark = pytest.mark.filterwarnings("ignore:.*optional topic")


def aqualoc_bag(tmp_path, imu_stamps=None, images=None, pressure_values=None):
    """An AQUALOC-layout bag written message by message (so it can hold what a writer refuses)."""
    rig = mono_rig(offset_ns=0)
    site = tmp_path / "Harbor_sites_sequences"
    write_kalibr(site / "harbor_calibration_files", "harbor", rig)
    bag = site / "harbor_sequence_01.bag"
    codec = rm.Codec(1)
    w = Bag1Writer(bag)
    rng = np.random.default_rng(0)
    for k, t in enumerate(imu_stamps if imu_stamps is not None else [T0 + i * 5_000_000 for i in range(100)]):
        arrival = T0 + k * 5_000_000 + 2_000_000  # the bag's record time: arrival order, whatever the header says
        w.write_raw(AQ.imu, rm.IMU, codec.encode(codec.imu(ImuSample(t, np.zeros(3), np.ones(3)), "imu", k), rm.IMU), arrival)
    for k, img in enumerate(images if images is not None else [rng.integers(0, 255, (48, 64), np.uint8)] * 5):
        t = T0 + 1_000_000 + k * 50_000_000
        enc = EncodedImage.from_array(img) if img.size else EncodedImage(b"", "raw", "x", 64, 48, "mono8", 64)
        msgtype, msg = codec.image(enc, t, "camera", k)
        w.write_raw(AQ.cameras[0].image, msgtype, codec.encode(msg, msgtype), t)
    for k, v in enumerate(pressure_values or []):
        t = T0 + k * 100_000_000
        w.write_raw(AQ.pressure, rm.FLUID_PRESSURE, codec.encode(codec.fluid_pressure(t, v, "p", k), rm.FLUID_PRESSURE), t)
    w.close()
    return bag


def drain(seq):
    for _ in seq.iter_messages():
        pass


def test_truncated_bag(tmp_path):
    bag = aqualoc_bag(tmp_path)
    data = bag.read_bytes()
    bag.write_bytes(data[: len(data) * 2 // 3])
    with pytest.raises(InputError, match=rf"{bag}: not a readable ROS 1 bag, truncated or not indexed"):
        open_sequence(bag)


def test_truncated_mcap(tmp_path):
    rig = mono_rig()
    imu, frames, _, _ = streams(rig, seconds=0.3)
    path = tmp_path / "cut.mcap"
    with mcap_writer(path, rig) as w:
        write_all(w, imu, frames, [])
    path.write_bytes(path.read_bytes()[:-200])
    with pytest.raises(InputError, match=rf"{path}: .*(truncated|summary)"):
        open_sequence(path)


def test_missing_topic(tmp_path):
    rig = stereo_rig()
    imu, frames, _, _ = streams(rig, seconds=0.2)
    tm = dataclasses.replace(load_topic_map("haud"), imu="/some/other/imu")
    bag = tmp_path / "noimu.bag"
    with bag_writer(bag, rig, tm, write_rig=False) as w:
        write_all(w, imu, frames, [])
    with pytest.raises(
        InputError,
        match=rf"{bag}: topic /zed2/zed_node/imu/data \(imu\) is not in the file; "
        r"topics in it: .*/some/other/imu",
    ):
        open_sequence(bag, kind="haud")


def test_empty_image(tmp_path):
    bag = aqualoc_bag(tmp_path, images=[np.zeros((48, 64), np.uint8), np.zeros((0, 0), np.uint8)])
    with pytest.raises(InputError, match=r"topic /camera/image_raw: image at \d+ ns is empty \(0 bytes\)"):
        drain(open_sequence(bag))


def test_empty_png_in_asl(tmp_path):
    rig = mono_rig()
    imu, frames, _, _ = streams(rig, seconds=0.2)
    with AslWriter(tmp_path / "a", rig) as w:
        write_all(w, imu, frames, [])
    victim = sorted((tmp_path / "a/mav0/cam0/data").iterdir())[1]
    victim.write_bytes(b"")
    with pytest.raises(InputError, match=rf"{victim}: image is empty \(0 bytes\)"):
        drain(open_sequence(tmp_path / "a"))


def test_wrong_image_size(tmp_path):
    bag = aqualoc_bag(tmp_path, images=[np.zeros((24, 32), np.uint8)])
    with pytest.raises(
        InputError,
        match=r"topic /camera/image_raw: image at \d+ ns is 32x24, cam0's calibrated "
        r"resolution is 64x48",
    ):
        drain(open_sequence(bag))


@pytest.mark.parametrize(
    "stamps,message",
    [
        ([T0, T0 + 5_000_000, T0 + 4_000_000], r"stamp 1600000000004000000 ns is not increasing \(previous 1600000000005000000 ns\)"),
        ([T0, T0 + 5_000_000, T0 + 5_000_000], r"stamp 1600000000005000000 ns is duplicated"),
        (
            [T0, T0 + 5_000_000, T0 + 505_000_000],
            r"IMU gap of 500.0 ms between 1600000000005000000 ns and "
            r"1600000000505000000 ns \(at most 100.0 ms allowed\)",
        ),
        ([1_600_000_000, 1_600_000_001], r"stamp 1600000000 ns looks like seconds"),
    ],
)
def test_bad_imu_stamps_in_a_bag(tmp_path, stamps, message):
    bag = aqualoc_bag(tmp_path, imu_stamps=stamps)
    with pytest.raises(InputError, match=rf"{bag}: topic /rtimulib_node/imu: {message}"):
        drain(open_sequence(bag))


def test_bad_stamps_in_csv_files(tmp_path):
    rig = mono_rig()
    imu, frames, _, _ = streams(rig, seconds=0.2)
    with AslWriter(tmp_path / "a", rig) as w:
        write_all(w, imu, frames, [])
    csv = tmp_path / "a/mav0/imu0/data.csv"
    lines = csv.read_text().splitlines()
    lines[3], lines[4] = lines[4], lines[3]
    csv.write_text("\n".join(lines) + "\n")
    with pytest.raises(InputError, match=rf"{csv}:5: column 'timestamp' value \d+ ns is not increasing"):
        drain(open_sequence(tmp_path / "a"))
    seconds = [ImuSample(s.t_ns // 1_000_000_000, s.gyro_b_radps, s.accel_b_mps2) for s in imu[:1]]
    raw = write_aqualoc_raw(tmp_path / "raw", "archaeo", 1, rig, seconds, frames)
    write_kalibr(tmp_path / "archaeo_calibration_files", "archaeo", rig)
    with pytest.raises(InputError, match=rf"{raw / 'imu_sequence_1.csv'}: stamp 1600000000 ns looks like seconds"):
        drain(open_sequence(raw))
    text = (raw / "imu_sequence_1.csv").read_text().replace("1600000000,", "1600000000.25,")
    (raw / "imu_sequence_1.csv").write_text(text)
    with pytest.raises(InputError, match=r"imu_sequence_1.csv:2: column 't_ns' has value '1600000000.25', not an integer"):
        drain(open_sequence(raw))


def test_groundtruth_index_past_the_last_image(tmp_path):
    bag = aqualoc_bag(tmp_path)  # 5 images
    gt = bag.parent / "harbor_groundtruth_files" / "new_harbor_colmap_traj_sequence_01.txt"
    write_colmap(gt, [0, 4, 5])
    with pytest.raises(
        InputError,
        match=rf"{gt}: line 3: column 'img_number' value 5 points past the last image "
        r"\(5 images in .*topic /camera/image_raw",
    ):
        _ = open_sequence(bag).groundtruth


def test_pressure_in_the_wrong_unit(tmp_path):
    bag = aqualoc_bag(tmp_path, pressure_values=[1013.25, 1014.0])  # a driver publishing mbar
    with pytest.raises(
        InputError,
        match=r"topic /barometer_node/pressure field 'fluid_pressure' = 1013.25 .*"
        r"\(set pressure_scale_to_pa",
    ):
        list(open_sequence(bag).iter_pressure())


def test_topic_map_with_a_misspelt_key(tmp_path):
    bad = tmp_path / "map.yaml"
    bad.write_text((load_topic_map.__globals__["DATASETS_DIR"] / "haud.yaml").read_text().replace("imu:", "imuu:"))
    with pytest.raises(ConfigError, match=rf"{bad}: unknown key 'imuu'"):
        open_sequence(tmp_path, topic_map=bad)


@pytest.mark.parametrize("to", ["asl", "mcap", "bag"])
def test_failed_convert_leaves_nothing(tmp_path, to, capsys):
    stamps = [T0 + i * 5_000_000 for i in range(60)] + [T0 + 102_000_000]  # goes back at the end
    bag = aqualoc_bag(tmp_path, imu_stamps=stamps)
    out_dir = tmp_path / "out"
    out_dir.mkdir()
    dst = out_dir / ("x" if to == "asl" else f"x.{to}")
    assert main(["convert", str(bag), str(dst), "--to", to, "--no-progress"]) == 1
    assert "not increasing" in capsys.readouterr().err
    assert list(out_dir.iterdir()) == []


def test_listed_frame_without_image_is_skipped_and_counted(tmp_path):
    rig = mono_rig()
    imu, frames, _, _ = streams(rig, seconds=0.3)
    with AslWriter(tmp_path / "a", rig) as w:
        write_all(w, imu, frames, [])
    sorted((tmp_path / "a/mav0/cam0/data").iterdir())[2].unlink()
    seq = open_sequence(tmp_path / "a")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        n = sum(1 for _ in seq.iter_frames())
        sum(1 for _ in seq.iter_frames())  # a second pass does not count twice
    assert n == len(frames) - 1 and seq.report.missing_images == 1
    assert any("1 listed frames have no image file; skipped" in str(w.message) for w in caught)
    with pytest.warns(UserWarning, match="1 listed frames have no image file"):
        assert main(["convert", str(tmp_path / "a"), str(tmp_path / "b.mcap"), "--to", "mcap", "--no-progress"]) == 0
    assert sum(1 for _ in open_sequence(tmp_path / "b.mcap").iter_frames()) == len(frames) - 1
