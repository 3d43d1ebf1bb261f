"""hvio run on any recording (issue #16): an ASL folder and its MCAP and ROS 1 bag conversions
give the same trajectory, byte for byte; an AQUALOC raw archive runs directly; no ASL copy is
written on the way."""

from __future__ import annotations

import json

import pytest

from hybrid_vio.cli.main import main
from hybrid_vio.io import open_sequence


@pytest.fixture(scope="module")
def tank(tmp_path_factory):
    from hybrid_vio.sim.config import load_scene
    from hybrid_vio.sim.simulate import simulate

    root = tmp_path_factory.mktemp("stream")
    simulate(load_scene("tank_survey"), seed=2, out_dir=root / "seq", duration_s=4.0, render_scale=0.5)
    return root / "seq"


@pytest.fixture
def no_asl_writes(monkeypatch):
    """Any ASL copy written while the test runs is an error."""
    import hybrid_vio.io.asl as asl

    def refuse(*args, **kwargs):
        raise AssertionError("an ASL copy was written")

    monkeypatch.setattr(asl.AslWriter, "__init__", refuse)


def _run(seq, config, out, *extra) -> dict:
    code = main(["run", "--seq", str(seq), "--config", str(config), "--out", str(out), "--no-mcap", *extra])
    assert code == 0
    return json.loads((out / "run.json").read_text())


@pytest.mark.parametrize("to", ["mcap", "bag"])
def test_a_conversion_runs_directly_to_the_same_bytes(tank, tmp_path, repo_root, to, no_asl_writes):
    config = repo_root / "configs" / "runtime" / "tank_survey.yaml"
    converted = tmp_path / f"seq.{to}"
    assert main(["convert", str(tank), str(converted), "--to", to]) == 0
    direct = _run(tank, config, tmp_path / "asl_run")
    streamed = _run(converted, config, tmp_path / f"{to}_run")
    assert streamed["source_format"] == ("mcap" if to == "mcap" else "bag") and direct["source_format"] == "asl"
    assert direct["counts"]["frames"] > 50 and streamed["counts"]["frames"] == direct["counts"]["frames"]
    a = (tmp_path / "asl_run" / "trajectory.tum").read_bytes()
    b = (tmp_path / f"{to}_run" / "trajectory.tum").read_bytes()
    assert a == b
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(["asl_run", f"{to}_run", converted.name])


def test_an_aqualoc_raw_archive_runs_directly(tank, tmp_path, repo_root, no_asl_writes):
    from hybrid_vio.data.rig import Rig
    from tests.io_synth import write_aqualoc_raw, write_kalibr

    src = open_sequence(tank)
    cam0 = src.rig.cameras[0]
    rig = Rig(name="tank_cam0", cameras=[cam0], imu=src.rig.imu)
    frames = [f for f in src.iter_frames()]
    left = [type("F", (), {"t_ns": f.t_ns, "image": f.left})() for f in frames]
    top = tmp_path / "Harbor_sites_sequences"
    write_kalibr(top / "harbor_calibration_files", "harbor", rig)
    raw = write_aqualoc_raw(top / "harbor_sequence_1_raw_data", "harbor", 1, rig, list(src.iter_imu()), left, list(src.iter_pressure()))
    code = main(
        [
            "run",
            "--seq",
            str(raw),
            "--config",
            str(repo_root / "configs" / "runtime" / "harbor_turbid.yaml"),
            "--out",
            str(tmp_path / "run"),
            "--no-mcap",
        ]
    )
    info = json.loads((tmp_path / "run" / "run.json").read_text())
    assert info["source_format"] == "aqualoc_raw" and info["mode"] == "mono"
    assert info["counts"]["frames"] == len(frames), info["counts"]
    assert code == (5 if info["status"] == "failed" else 0)
    assert info["counts"]["initialised_frames"] > 0
