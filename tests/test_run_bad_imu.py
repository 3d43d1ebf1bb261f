"""hvio run on a real EuRoC sequence whose IMU file has a 3-s gap, a stamp that jumps back and a
NaN row (issue 7, acceptance 5): each is reported in run.json and the run goes on to the end."""

from __future__ import annotations

import json
import shutil

from hybrid_vio.cli.main import main


def _bad_imu_sequence(euroc_micro, tmp_path):
    """The 45 real frames re-stamped 0.1 s apart (4.4 s; the platform is nearly still) and the
    real IMU of that span with rows 1.0-4.0 s removed, one row stamped back and one NaN row."""
    src, dst = euroc_micro / "mav0", tmp_path / "seq" / "mav0"
    (dst / "imu0").mkdir(parents=True)
    shutil.copy(src / "body.yaml", dst / "body.yaml")
    rows = [r for r in (src / "cam0" / "data.csv").read_text().splitlines() if r and not r.startswith("#")]
    t0 = int(rows[0].split(",")[0])
    for cam in ("cam0", "cam1"):
        (dst / cam).mkdir()
        shutil.copy(src / cam / "sensor.yaml", dst / cam / "sensor.yaml")
        (dst / cam / "data").symlink_to(src / cam / "data")
        names = [r.split(",")[1] for r in (src / cam / "data.csv").read_text().splitlines() if r and not r.startswith("#")]
        lines = ["#timestamp [ns],filename"] + [f"{t0 + i * 100_000_000},{n}" for i, n in enumerate(names)]
        (dst / cam / "data.csv").write_text("\n".join(lines) + "\n")
    shutil.copy(src / "imu0" / "sensor.yaml", dst / "imu0" / "sensor.yaml")
    imu = [r for r in (src / "imu0" / "data.csv").read_text().splitlines() if r and not r.startswith("#")]
    out, n_kept = ["#timestamp [ns],w_x,w_y,w_z,a_x,a_y,a_z"], 0
    for r in imu:
        dt_s = (int(r.split(",")[0]) - t0) * 1e-9
        if dt_s > 5.0:
            break
        if 1.0 <= dt_s < 4.0:
            continue  # the 3-s gap
        out.append(r)
        n_kept += 1
        if n_kept == 60:  # a stamp 20 ms back in time
            cells = out[-1].split(",")
            out.append(",".join([str(int(cells[0]) - 20_000_000)] + cells[1:]))
        if n_kept == 120:  # a NaN accelerometer reading, 1 ms after the last good row
            cells = out[-1].split(",")
            out.append(",".join([str(int(cells[0]) + 1_000_000)] + cells[1:4] + ["nan"] + cells[5:]))
    (dst / "imu0" / "data.csv").write_text("\n".join(out) + "\n")
    return dst.parent


def test_bad_imu_is_reported_and_the_run_goes_on(euroc_micro, repo_root, tmp_path, capsys):
    seq = _bad_imu_sequence(euroc_micro, tmp_path)
    out = tmp_path / "run"
    code = main(["run", "--seq", str(seq), "--config", str(repo_root / "configs/runtime/euroc.yaml"), "--out", str(out)])
    assert code == 0, capsys.readouterr().err
    run = json.loads((out / "run.json").read_text())
    kinds = [e["kind"] for e in run["events"]]
    assert "time_jump" in kinds and "nan_measurement" in kinds and "imu_gap" in kinds, kinds
    details = " ".join(e["detail"] for e in run["events"])
    assert "imu0/data.csv" in details  # the file is named
    assert run["counts"]["frames"] == 45  # every frame processed, before and after the gap
    assert run["counts"]["reinitialisations"] >= 1
    traj = [r for r in (out / "trajectory.tum").read_text().splitlines() if r and not r.startswith("#")]
    assert len(traj) >= 40
