"""Issue 17, CLI and files: every `hvio` command (but `run` and `check-config`, tested beside
their code) refuses a bad flag with exit 2 naming flag and value, reports an output it cannot
write with exit 1 naming the path and the OS reason (never a traceback), refuses an output that
is its own input, replaces an output folder only whole, and honours the umask.

Unwritable outputs, as root too: these tests may run as root, where a chmod-ed folder does not
stop a write. Two outputs fail for every user: a path under a regular FILE (the OS answers "Not
a directory", named with the file in the way) and, where the machine mounts it read-only, a file in /sys ("Permission denied").
A chmod 0555 folder is added when the tests run as a normal user. The cases and their messages
are the table of docs/robustness_cli.md (tools/robustness/cli_cases.py runs the same list).
"""

from __future__ import annotations

import os
import stat
import subprocess
import sys
from pathlib import Path

import pytest

from hybrid_vio.cli.main import main
from hybrid_vio.eval.perturb import lissajous
from hybrid_vio.io.atomic import current_umask, replaced_in_place, staged_folder, write_text_atomic
from hybrid_vio.io.trajectory_formats import write_tum

REPO = Path(__file__).resolve().parents[1]


def _sys_is_read_only() -> bool:
    try:
        with open("/sys/.hvio-write-probe", "w"):
            pass
    except OSError:
        return True
    os.unlink("/sys/.hvio-write-probe")
    return False


def unwritable_places(tmp_path: Path) -> list[tuple[Path, str]]:
    """(folder that cannot take a new file, the OS reason expected in the message)."""
    blocker = tmp_path / "file.txt"
    blocker.write_text("a regular file, not a folder\n")
    places = [(blocker / "sub", "is a file, not a folder")]
    if Path("/sys").is_dir() and _sys_is_read_only():
        places.append((Path("/sys"), ""))  # EACCES or EPERM or EROFS, as the mount says
    if os.geteuid() != 0:
        ro = tmp_path / "ro"
        ro.mkdir()
        ro.chmod(0o555)
        places.append((ro, "Permission denied"))
    return places


def run_cli(capsys, *argv) -> tuple[int, str]:
    code = main(list(argv))
    err = capsys.readouterr().err
    assert "Traceback" not in err
    return code, err


@pytest.fixture
def traj_pair(tmp_path):
    gt = lissajous(200, 20.0, seed=1, source="gt")
    write_tum(tmp_path / "gt.tum", gt)
    write_tum(tmp_path / "est.tum", gt)
    return tmp_path / "gt.tum", tmp_path / "est.tum"


# ---- flags: exit 2, naming the flag and the value --------------------------------------------

BAD_FLAGS = [
    (["eval", "traj", "--gt", "G", "--est", "E", "--t-max-diff", "-1"], "argument --t-max-diff: -1 is outside >= 0"),
    (["eval", "traj", "--gt", "G", "--est", "E", "--t-offset", "nan"], "argument --t-offset: 'nan' is not a finite"),
    (["eval", "traj", "--gt", "G", "--est", "E", "--align-first", "0"], "argument --align-first: 0 is outside >= 1"),
    (
        ["eval", "traj", "--gt", "G", "--est", "E", "--rpe", "0.5f"],
        ("argument --rpe: RPE delta in frames must be an integer >= 1, got 0.5"),
    ),
    (["eval", "traj", "--gt", "", "--est", "E"], "argument --gt: empty path"),
    (["eval", "traj", "--gt", "G", "--est", "E", "--bogus"], "unrecognized arguments: --bogus"),
    (["eval", "suite", "R", "--gt-root", "G", "--t-max-diff", "x"], "argument --t-max-diff: 'x' is not a number"),
    (["eval", "detector", "--images", "I", "--annotations", "A", "--max-images", "-3"], "argument --max-images: -3 is outside >= 0"),
    (["convert", "S", "D", "--to", "asl", "--max-imu-gap-ms", "0"], "argument --max-imu-gap-ms: 0 ms is outside > 0"),
    (["convert", "S", "D", "--to", "zip"], "argument --to: invalid choice: 'zip'"),
    (["simulate", "--scene", "tank_survey", "--out", "O", "--scale", "5"], "argument --scale: 5 is outside [0.1, 1]"),
    (["simulate", "--scene", "tank_survey", "--out", "O", "--duration", "-2"], "argument --duration: -2 s is outside > 0"),
    (["simulate", "--scene", "tank_survey", "--out", "O", "--seed", "-1"], "argument --seed: -1 is outside >= 0"),
    (["simulate", "--scene", "tank_survey", "--out", "O", "--workers", "100"], "argument --workers: 100 is outside [0, 64]"),
    (["simulate", "--scene", "tank_survey", "--out", "O", "--seed", "1.5"], "argument --seed: '1.5' is not an integer"),
    (["calib", "import", "--euroc", "M", "--out", "O", "--camera-rate-hz", "0"], "argument --camera-rate-hz: 0 Hz is outside > 0"),
    (["export", "reliability", "--init-seed", "-4", "--out", "O"], "argument --init-seed: -4 is outside"),
    (["train", "detector", "--config", " "], "argument --config: empty path"),
    (["demo", "--out", ""], "argument --out: empty path"),
    (["version", "--verbose"], "unrecognized arguments: --verbose"),
]


@pytest.mark.parametrize("argv,message", BAD_FLAGS, ids=[" ".join(a[:2]) + f" {k}" for k, (a, _) in enumerate(BAD_FLAGS)])
def test_bad_flag_exits_2_naming_flag_and_value(capsys, argv, message):
    code, err = run_cli(capsys, *argv)
    assert code == 2, err
    assert message in err


# ---- unwritable outputs: exit 1, the path and the OS reason ----------------------------------


def test_eval_traj_json_and_plot_into_an_unwritable_place(tmp_path, traj_pair, capsys):
    gt, est = traj_pair
    for place, reason in unwritable_places(tmp_path):
        for flag, name in (("--json", "out.json"), ("--plot", "out.png")):
            out = place / name
            code, err = run_cli(capsys, "eval", "traj", "--gt", str(gt), "--est", str(est), flag, str(out))
            assert code == 1, err
            assert f"{out}: cannot write" in err and reason in err


@pytest.fixture
def suite_runs(tmp_path, traj_pair):
    """RUNS_DIR with one method x sequence x run, and the --gt-root holding that sequence."""
    gt, _ = traj_pair
    run = tmp_path / "runs" / "m" / "seq" / "run_0"
    run.mkdir(parents=True)
    (run / "trajectory.tum").write_text(gt.read_text())
    (tmp_path / "gts").mkdir()
    (tmp_path / "gts" / "seq.tum").write_text(gt.read_text())
    return tmp_path / "runs", tmp_path / "gts"


def test_eval_suite_into_an_unwritable_place(tmp_path, suite_runs, capsys):
    for place, reason in unwritable_places(tmp_path):
        code, err = run_cli(
            capsys, "eval", "suite", str(suite_runs[0]), "--gt-root", str(suite_runs[1]), "--out", str(place / "suite"), "--no-plots"
        )
        assert code == 1, err
        assert f"{place / 'suite'}" in err and "cannot write" in err and reason in err


def test_eval_detector_json_is_checked_before_the_detector_runs(tmp_path, capsys):
    for place, reason in unwritable_places(tmp_path):
        out = place / "report.json"
        code, err = run_cli(
            capsys, "eval", "detector", "--images", str(tmp_path), "--annotations", str(tmp_path / "a.json"), "--json", str(out)
        )
        assert code == 1, err
        assert f"{out}: cannot write" in err and reason in err


@pytest.fixture
def asl_source(tmp_path):
    from io_synth import mono_rig, streams, write_all

    from hybrid_vio.io.asl import AslWriter

    rig = mono_rig()
    imu, frames, pressure, gt = streams(rig, seconds=0.3)
    src = tmp_path / "src_asl"
    with AslWriter(src, rig) as w:
        write_all(w, imu, frames, pressure, gt)
    (src / "notes.txt").write_text("a side file the ASL reader does not know\n")
    return src


def test_convert_into_an_unwritable_place(tmp_path, asl_source, capsys):
    for place, reason in unwritable_places(tmp_path):
        for to, name in (("asl", "out_asl"), ("mcap", "out.mcap"), ("bag", "out.bag")):
            out = place / name
            code, err = run_cli(capsys, "convert", str(asl_source), str(out), "--to", to, "--no-progress")
            assert code == 1, err
            assert str(place) in err and reason in err


def test_convert_onto_its_own_source_is_refused_and_the_source_kept(tmp_path, asl_source, capsys):
    before = sorted(p.relative_to(asl_source) for p in asl_source.rglob("*"))
    for dst in (asl_source, asl_source.parent):  # the source itself, or a folder holding it
        code, err = run_cli(capsys, "convert", str(asl_source), str(dst), "--to", "asl", "--overwrite", "--no-progress")
        assert code == 2, err
        assert f"DST {dst} is the input SRC {asl_source}" in err
    assert sorted(p.relative_to(asl_source) for p in asl_source.rglob("*")) == before
    assert (asl_source / "notes.txt").read_text().startswith("a side file")


def test_convert_library_refuses_its_own_source_too(asl_source):
    from hybrid_vio.errors import OutputError
    from hybrid_vio.io.asl import AslSequence
    from hybrid_vio.io.convert import convert

    with pytest.raises(OutputError, match="is the source"):
        convert(AslSequence(asl_source), asl_source, "asl", overwrite=True)
    assert (asl_source / "notes.txt").is_file()


def test_simulate_into_an_unwritable_place_fails_before_rendering(tmp_path, capsys):
    for place, reason in unwritable_places(tmp_path):
        code, err = run_cli(capsys, "simulate", "--scene", "tank_survey", "--short", "--out", str(place / "sim"))
        assert code == 1, err
        assert str(place) in err and "cannot write" in err and reason in err


def test_simulate_refuses_a_non_empty_folder_and_its_scene_file(tmp_path, capsys):
    out = tmp_path / "full"
    out.mkdir()
    (out / "keep.txt").write_text("x")
    code, err = run_cli(capsys, "simulate", "--scene", "tank_survey", "--short", "--out", str(out))
    assert code == 1 and f"{out}: output folder is not empty" in err and "--overwrite" in err
    scene = REPO / "configs" / "bench" / "tank_survey.yaml"
    code, err = run_cli(capsys, "simulate", "--scene", str(scene), "--out", str(scene), "--overwrite")
    assert code == 2 and "is the input --scene" in err
    assert (out / "keep.txt").is_file() and scene.is_file()


def test_calib_import_into_an_unwritable_place_and_onto_its_input(tmp_path, capsys):
    from io_synth import mono_rig, write_kalibr

    camchain, imu = write_kalibr(tmp_path / "kalibr", "site", mono_rig())
    for place, reason in unwritable_places(tmp_path):
        out = place / "rig.yaml"
        code, err = run_cli(capsys, "calib", "import", "--kalibr", str(camchain), str(imu), "--out", str(out))
        assert code == 1, err
        assert str(place) in err and reason in err
    text = imu.read_text()
    code, err = run_cli(capsys, "calib", "import", "--kalibr", str(camchain), str(imu), "--out", str(imu))
    assert code == 2 and f"--out {imu} is the input --kalibr" in err
    assert imu.read_text() == text


def test_export_into_an_unwritable_place_and_onto_its_checkpoint(tmp_path, capsys):
    for place, reason in unwritable_places(tmp_path):
        out = place / "m.onnx"
        code, err = run_cli(capsys, "export", "reliability", "--init-seed", "1", "--out", str(out))
        assert code == 1, err
        assert str(place) in err and reason in err
    ckpt = tmp_path / "w.pt"
    ckpt.write_bytes(b"weights")
    code, err = run_cli(capsys, "export", "reliability", "--checkpoint", str(ckpt), "--out", str(ckpt))
    assert code == 2 and "is the input --checkpoint" in err and ckpt.read_bytes() == b"weights"


def test_train_detector_out_dir_is_checked_before_training(tmp_path, capsys):
    for place, reason in unwritable_places(tmp_path):
        code, err = run_cli(
            capsys,
            "train",
            "detector",
            "--config",
            str(REPO / "configs" / "train" / "detector.yaml"),
            "--out-dir",
            str(place / "train"),
            "--no-progress",
        )
        assert code == 1, err
        assert f"{place / 'train'}: cannot write" in err and reason in err


def test_demo_into_an_unwritable_place_or_a_foreign_folder(tmp_path, capsys):
    for place, reason in unwritable_places(tmp_path):
        code, err = run_cli(capsys, "demo", "--out", str(place / "demo"))
        assert code == 1, err
        assert f"{place / 'demo'}: cannot write" in err and reason in err
    foreign = tmp_path / "home"
    foreign.mkdir()
    (foreign / "thesis.tex").write_text("years of work")
    code, err = run_cli(capsys, "demo", "--out", str(foreign))
    assert code == 1 and f"{foreign}: output folder is not empty" in err
    assert (foreign / "thesis.tex").read_text() == "years of work"


def test_eval_traj_json_onto_its_own_input(traj_pair, capsys):
    gt, est = traj_pair
    text = est.read_text()
    code, err = run_cli(capsys, "eval", "traj", "--gt", str(gt), "--est", str(est), "--json", str(est))
    assert code == 2 and f"--json {est} is the input --est" in err
    code, err = run_cli(capsys, "eval", "traj", "--gt", str(gt), "--est", str(est), "--plot", str(gt))
    assert code == 2 and f"--plot {gt} is the input --gt" in err
    assert est.read_text() == text


# ---- output folders: refused when foreign, replaced whole ------------------------------------


def test_eval_suite_replaces_its_own_output_and_refuses_a_foreign_one(tmp_path, suite_runs, capsys):
    out = tmp_path / "report"
    argv = ["eval", "suite", str(suite_runs[0]), "--gt-root", str(suite_runs[1]), "--out", str(out), "--no-plots"]
    assert run_cli(capsys, *argv)[0] == 0
    (out / "stale.png").write_text("from an earlier suite")
    assert run_cli(capsys, *argv)[0] == 0  # an earlier suite output: replaced whole, the stale file gone
    assert not (out / "stale.png").exists() and (out / "suite.json").is_file()
    foreign = tmp_path / "docs"
    foreign.mkdir()
    (foreign / "paper.md").write_text("mine")
    argv[argv.index(str(out))] = str(foreign)
    code, err = run_cli(capsys, *argv)
    assert code == 1 and f"{foreign}: output folder is not empty" in err and "--overwrite" in err
    assert (foreign / "paper.md").is_file()
    assert run_cli(capsys, *argv, "--overwrite")[0] == 0
    assert not (foreign / "paper.md").exists() and (foreign / "suite.md").is_file()


def test_the_current_folder_is_never_replaced(tmp_path, capsys, monkeypatch):
    work = tmp_path / "work"
    (work / "sub").mkdir(parents=True)
    monkeypatch.chdir(work / "sub")
    for out in (work / "sub", work):
        code, err = run_cli(capsys, "demo", "--out", str(out), "--overwrite")
        assert code == 1 and f"{out}: is the current folder or holds it" in err
    assert (work / "sub").is_dir()


def test_a_failed_staged_folder_leaves_the_old_output_whole(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    (out / "old.txt").write_text("old")
    with pytest.raises(RuntimeError), staged_folder(out, overwrite=True) as tmp:
        (tmp / "new.txt").write_text("half")
        raise RuntimeError("the work failed")
    assert sorted(p.name for p in out.iterdir()) == ["old.txt"]
    assert [p.name for p in tmp_path.iterdir()] == ["out"]  # no temporary left behind
    with pytest.raises(KeyboardInterrupt), replaced_in_place(out, overwrite=True):
        (out / "new.txt").write_text("half")
        raise KeyboardInterrupt
    assert sorted(p.name for p in out.iterdir()) == ["old.txt"]
    assert [p.name for p in tmp_path.iterdir()] == ["out"]


# ---- permissions follow the umask ------------------------------------------------------------


@pytest.fixture
def umask():
    old = os.umask(0o022)
    yield lambda m: os.umask(m)
    os.umask(old)


@pytest.mark.parametrize("mask", [0o022, 0o002, 0o077])
def test_outputs_honour_the_umask(tmp_path, traj_pair, umask, capsys, mask):
    umask(mask)
    assert current_umask() == mask
    gt, est = traj_pair
    out = tmp_path / f"m{mask:o}"
    write_text_atomic(out / "a.txt", "x")
    assert stat.S_IMODE((out / "a.txt").stat().st_mode) == 0o666 & ~mask
    assert stat.S_IMODE(out.stat().st_mode) == 0o777 & ~mask
    with staged_folder(out / "folder") as tmp:
        (tmp / "f").write_text("y")
    assert stat.S_IMODE((out / "folder").stat().st_mode) == 0o777 & ~mask
    assert main(["eval", "traj", "--gt", str(gt), "--est", str(est), "--json", str(out / "r.json"), "--plot", str(out / "r.png")]) == 0
    for name in ("r.json", "r.png"):
        assert stat.S_IMODE((out / name).stat().st_mode) == 0o666 & ~mask, name


def test_convert_output_honours_the_umask(tmp_path, asl_source, umask, capsys):
    umask(0o002)
    for to, name in (("asl", "o_asl"), ("mcap", "o.mcap"), ("bag", "o.bag")):
        assert main(["convert", str(asl_source), str(tmp_path / name), "--to", to, "--no-progress"]) == 0
        mode = stat.S_IMODE((tmp_path / name).stat().st_mode)
        assert mode == (0o775 if to == "asl" else 0o664), (to, oct(mode))
    assert stat.S_IMODE((tmp_path / "o_asl" / "mav0" / "imu0" / "data.csv").stat().st_mode) == 0o664


def test_calib_import_honours_the_umask(tmp_path, umask, capsys):
    from io_synth import mono_rig, write_kalibr

    camchain, imu = write_kalibr(tmp_path / "kalibr", "site", mono_rig())
    umask(0o002)
    out = tmp_path / "rigs" / "rig.yaml"
    assert main(["calib", "import", "--kalibr", str(camchain), str(imu), "--out", str(out)]) == 0
    assert stat.S_IMODE(out.stat().st_mode) == 0o664 and stat.S_IMODE(out.parent.stat().st_mode) == 0o775


def test_export_honours_the_umask(tmp_path, umask, capsys):
    umask(0o002)
    assert main(["export", "reliability", "--init-seed", "3", "--out", str(tmp_path / "m.onnx")]) == 0
    assert stat.S_IMODE((tmp_path / "m.onnx").stat().st_mode) == 0o664


# ---- the real program: exit code and stderr of a separate process ----------------------------


def test_no_traceback_from_the_real_program(tmp_path, traj_pair):
    gt, est = traj_pair
    out = tmp_path / "file.txt"
    out.write_text("x")
    p = subprocess.run(
        [
            sys.executable,
            "-m",
            "hybrid_vio.cli.main",
            "eval",
            "traj",
            "--gt",
            str(gt),
            "--est",
            str(est),
            "--json",
            str(out / "sub" / "r.json"),
        ],
        capture_output=True,
        text=True,
        cwd=REPO,
        check=False,
    )
    assert p.returncode == 1
    assert "Traceback" not in p.stderr and "cannot write (Not a directory: " in p.stderr
    p = subprocess.run(
        [sys.executable, "-m", "hybrid_vio.cli.main", "eval", "traj", "--gt", str(gt), "--est", str(est), "--t-max-diff", "-1"],
        capture_output=True,
        text=True,
        cwd=REPO,
        check=False,
    )
    assert p.returncode == 2 and "argument --t-max-diff: -1 is outside >= 0" in p.stderr


def test_an_os_error_no_layer_typed_is_still_one_line(tmp_path, capsys, monkeypatch):
    """The safety net in main(): an OSError from code that did not wrap it (here: a reader)."""
    import hybrid_vio.io.trajectory_formats as tf

    def broken(*_a, **_k):
        raise PermissionError(13, "Permission denied", str(tmp_path / "locked.tum"))

    monkeypatch.setattr(tf, "read_trajectory", broken)
    code, err = run_cli(capsys, "eval", "traj", "--gt", "g", "--est", "e")
    assert code == 1 and f"hvio eval: error: {tmp_path / 'locked.tum'}: Permission denied" in err


def test_help_and_version_return_0(capsys):
    assert main(["--help"]) == 0
    assert main(["--version"]) == 0
    assert main(["eval", "traj", "--help"]) == 0
    assert "--t-max-diff" in capsys.readouterr().out
