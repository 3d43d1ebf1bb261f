"""Simulator acceptance 2 and 5: ground truth agrees with the pixels, bad parameters are typed
errors, same seed gives the same bytes. Small images and short runs keep it fast."""

from __future__ import annotations

import filecmp
import json
from dataclasses import replace
from pathlib import Path

import cv2
import numpy as np
import pytest
from scipy.spatial.transform import Rotation, Slerp

from hybrid_vio.cli.main import main
from hybrid_vio.errors import ConfigError, InputError
from hybrid_vio.io.asl import AslSequence
from hybrid_vio.sim.config import load_scene
from hybrid_vio.sim.simulate import simulate


def _dense_tank(**render):
    """The tank with a crowded ranch so that every frame sees animals."""
    s = load_scene("tank_survey")
    s = replace(
        s,
        animals=replace(s.animals, counts={"sea_cucumber": 70, "sea_urchin": 70, "scallop": 60, "starfish": 30}),
        seabed=replace(s.seabed, size_m=(10.0, 6.0), walls_height_m=2.0),
        trajectory=replace(s.trajectory, lanes=2, lane_spacing_m=2.0, margin_m=1.8),
    )
    if render:
        s = replace(s, render=replace(s.render, **render))
    return s


def _T_w_b_at(gt, t_ns: int) -> np.ndarray:
    slerp = Slerp(gt.t_ns.astype(np.float64), Rotation.from_quat(gt.q_w_xyzw))
    T = np.eye(4)
    T[:3, :3] = slerp([float(t_ns)]).as_matrix()[0]
    T[:3, 3] = [np.interp(t_ns, gt.t_ns, gt.p_w[:, k]) for k in range(3)]
    return T


@pytest.fixture(scope="module")
def dense_seq(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("sim") / "tank"
    simulate(_dense_tank(), seed=11, out_dir=out, duration_s=1.0, render_scale=0.5)
    return out


def test_animals_project_into_their_rendered_boxes(dense_seq):
    seq = AslSequence(dense_seq)
    gt = seq.groundtruth
    animals = {a["id"]: a for a in json.loads((dense_seq / "animals.json").read_text())["animals"]}
    checked = inside = 0
    for k, cam in enumerate(seq.rig.cameras):
        coco = json.loads((dense_seq / "mav0" / f"cam{k}" / "annotations.json").read_text())
        assert {c["id"]: c["name"] for c in coco["categories"]} == {0: "sea_cucumber", 1: "sea_urchin", 2: "scallop", 3: "starfish"}
        images = {im["id"]: im for im in coco["images"]}
        assert all((dense_seq / "mav0" / f"cam{k}" / "data" / im["file_name"]).exists() for im in images.values())
        dist = np.array(cam.distortion)
        for ann in coco["annotations"]:
            im = images[ann["image_id"]]
            x, y, w, h = ann["bbox"]
            if x <= 0 or y <= 0 or x + w >= cam.width or y + h >= cam.height or ann["area"] < 30:
                continue  # clipped by the image border: the centre may lie outside
            a = animals[ann["instance_id"]]
            assert a["category_id"] == ann["category_id"]
            T_w_c = _T_w_b_at(gt, im["timestamp_ns"] + cam.time_offset_ns) @ cam.T_b_c
            p_c = np.linalg.inv(T_w_c) @ np.array([*a["p_w_m"], 1.0])
            # OpenCV's projection, independent of the simulator's own code
            uv, _ = cv2.projectPoints(p_c[None, :3], np.zeros(3), np.zeros(3), cam.K, dist)
            u, v = uv.reshape(2)
            checked += 1
            inside += (x - 1.5 <= u <= x + w + 1.5) and (y - 1.5 <= v <= y + h + 1.5)
    assert checked >= 40, f"only {checked} unclipped boxes"
    # a convex body's centre projects inside its silhouette; occlusion by a neighbour may hide it
    assert inside / checked > 0.95, f"{inside}/{checked} centres inside their boxes"


def test_stereo_disparity_matches_groundtruth_depth(tmp_path):
    s = _dense_tank(blur_taps=1)
    s = replace(s, water=replace(s.water, snow_per_m3=0.0))
    cams = tuple(replace(c, distortion_model="none", distortion=()) for c in s.rig.cameras)  # rectified pair
    s = replace(s, rig=replace(s.rig, cameras=cams))
    out = tmp_path / "stereo"
    simulate(s, seed=5, out_dir=out, duration_s=0.2, render_scale=0.5)
    seq = AslSequence(out)
    T = seq.rig.T_c0_c1()
    baseline = float(T[0, 3])
    assert baseline == pytest.approx(0.12, abs=1e-9) and np.allclose(T[:3, :3], np.eye(3), atol=1e-9)
    fx = seq.rig.cameras[0].fx
    frame = next(iter(seq.iter_frames()))
    left = cv2.cvtColor(frame.left, cv2.COLOR_BGR2GRAY)
    right = cv2.cvtColor(frame.right, cv2.COLOR_BGR2GRAY)
    sgbm = cv2.StereoSGBM_create(
        minDisparity=0, numDisparities=96, blockSize=7, P1=8 * 49, P2=32 * 49, uniquenessRatio=10, speckleWindowSize=50, speckleRange=2
    )
    disp = sgbm.compute(left, right).astype(np.float32) / 16.0
    depth = seq.depth(0, frame.t_ns)
    assert depth is not None
    expected = fx * baseline / depth
    ok = (disp > 1.0) & np.isfinite(expected) & (depth < 4.0)
    assert ok.sum() > 0.2 * ok.size, f"only {ok.sum()} matched pixels"
    err = np.abs(disp[ok] - expected[ok])
    # SGBM itself is biased by ~0.3 px on the steeply slanted floor (fronto-parallel windows)
    assert np.median(err) < 0.6, f"median disparity error {np.median(err):.3f} px"
    assert np.mean(err < 1.5) > 0.8
    # sub-pixel: warping the right image by the ground-truth disparity aligns it best with the
    # left one (shifted by +-0.5 px the photometric error grows)
    H, W = depth.shape
    u, v = np.meshgrid(np.arange(W, dtype=np.float32), np.arange(H, dtype=np.float32))
    valid = np.isfinite(expected) & (u - expected > 2) & (depth < 4.0)
    residual = {}
    for shift in (-0.5, 0.0, 0.5):
        mx = np.where(valid, u - expected + shift, 0).astype(np.float32)
        warped = cv2.remap(right.astype(np.float32), mx, v, cv2.INTER_LINEAR)
        residual[shift] = float(np.abs(warped - left.astype(np.float32))[valid].mean())
    assert residual[0.0] < min(residual[-0.5], residual[0.5]) - 0.05, residual


def test_same_seed_same_bytes_in_one_process_or_two(tmp_path):
    s = load_scene("pool_repetitive")
    a, b = tmp_path / "a", tmp_path / "b"
    simulate(s, seed=7, out_dir=a, duration_s=0.25, render_scale=0.2, workers=1)
    simulate(s, seed=7, out_dir=b, duration_s=0.25, render_scale=0.2, workers=2)  # frames from worker processes
    files = sorted(p.relative_to(a) for p in a.rglob("*") if p.is_file())
    assert len(files) > 10
    assert files == sorted(p.relative_to(b) for p in b.rglob("*") if p.is_file())
    different = [str(f) for f in files if not filecmp.cmp(a / f, b / f, shallow=False)]
    assert different == []


def test_blackout_frames_are_near_black(tmp_path):
    out = tmp_path / "bo"
    simulate(load_scene("blackout"), seed=0, out_dir=out, duration_s=4.0, render_scale=0.15, write_depth=False)
    seq = AslSequence(out)
    t0 = seq.groundtruth.t_ns[0]
    means = [(f.t_ns - t0, float(f.left.mean())) for f in seq.iter_frames()]
    dark = [m for t, m in means if 1.1e9 < t < 2.9e9]
    lit = [m for t, m in means if t < 0.9e9 or t > 3.1e9]
    assert dark and lit and max(dark) < 20 and min(lit) > 4 * max(dark)


def test_bad_parameters_are_typed_errors(tmp_path, capsys):
    with pytest.raises(InputError, match="unknown scene 'atlantis'.*tank_survey"):
        load_scene("atlantis")
    with pytest.raises(InputError, match="--duration -1.0 s must be a positive"):
        simulate(load_scene("tank_survey"), seed=0, out_dir=tmp_path / "x", duration_s=-1.0)
    assert main(["simulate", "--scene", "atlantis", "--out", str(tmp_path / "y")]) == 1
    assert "unknown scene" in capsys.readouterr().err
    assert main(["simulate", "--scene", "tank_survey", "--duration", "-2", "--out", str(tmp_path / "z")]) == 2
    assert not (tmp_path / "z").exists()
    # a rig without cameras
    urdf = tmp_path / "nocam.urdf"
    urdf.write_text(
        '<robot name="r"><link name="base_link"/><link name="imu_link"/>'
        '<joint name="j" type="fixed"><parent link="base_link"/><child link="imu_link"/></joint></robot>'
    )
    s = load_scene("tank_survey")
    s = replace(s, rig=replace(s.rig, urdf=str(urdf)))
    with pytest.raises(InputError, match="nocam.urdf: the rig has no camera"):
        simulate(s, seed=0, out_dir=tmp_path / "w", duration_s=1.0)
    # a scene file with a typo in a key names the file and the key
    bad = tmp_path / "bad.yaml"
    bad.write_text(
        (Path(__file__).parents[1] / "configs/bench/tank_survey.yaml")
        .read_text()
        .replace("name: tank_survey", "name: bad")
        .replace("speed_mps", "speed_mph")
    )
    with pytest.raises(ConfigError, match="bad.yaml: unknown key 'trajectory.speed_mph'"):
        load_scene(str(bad))


@pytest.mark.parametrize("name", ["tank_survey", "harbor_turbid", "pool_repetitive", "agile_blur", "blackout"])
def test_every_bench_scene_loads_and_builds_its_rig(name):
    from hybrid_vio.sim.kinematics import build_rig

    s = load_scene(name)
    rig = build_rig(name, s.rig)
    assert len(rig.cameras) == len(s.rig.cameras)
    # cameras tilted towards the floor: optical axis has a downward world component at level flight
    z_axis_b = rig.cameras[0].T_b_c[:3, 2]
    assert z_axis_b[2] < -0.3 and z_axis_b[0] > 0.1


def test_marine_snow_splat_is_centred_on_the_particle_and_non_negative():
    """A particle's bilinear splat has non-negative weights and its intensity centroid is the
    particle's projection (pixel centres at integer coordinates, as in project())."""
    from hybrid_vio.sim.camera import project
    from hybrid_vio.sim.snow import MarineSnow

    s = load_scene("tank_survey")
    cam = s.rig.cameras[0]
    snow = MarineSnow(0.0, 0)
    p_c = np.array([[0.137, -0.071, 2.0]])  # sub-pixel position, far enough to be sharp
    snow.p_cell, snow.size_m, snow.brightness = p_c, np.array([0.002]), np.array([1.0])
    T_w_c = np.eye(4)  # world = camera: the particle's periodic copies are all out of view
    depth = np.full((cam.height, cam.width), np.inf, dtype=np.float32)
    img = snow.render(cam, T_w_c, [], s.lights, s.water, 1.0, 0.0, depth)[1]  # green channel
    assert img.min() >= 0.0
    ((u, v),) = project(cam, p_c)[0]
    near = np.zeros_like(img, dtype=bool)
    near[int(v) - 3 : int(v) + 4, int(u) - 3 : int(u) + 4] = True
    w = np.where(near, img, 0.0)
    vv, uu = np.mgrid[0 : cam.height, 0 : cam.width]
    assert abs((w * uu).sum() / w.sum() - u) < 1e-3
    assert abs((w * vv).sum() / w.sum() - v) < 1e-3
