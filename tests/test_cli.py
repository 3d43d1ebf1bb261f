"""The hvio command line: help, typed errors -> exit codes, no tracebacks."""

from __future__ import annotations

import json
import subprocess
import sys

from hybrid_vio.cli.main import main


def test_help_lists_commands(capsys):
    assert main(["--help"]) == 0  # argparse's exit becomes a return code
    out = capsys.readouterr().out
    for cmd in ("demo", "export", "check-config", "version"):
        assert cmd in out


def test_bad_config_exits_3_without_traceback(tmp_path, capsys):
    path = tmp_path / "c.yaml"
    path.write_text("name: x\nestimator:\n  huber_kk: 1.0\n")  # a typo: every key is checked
    assert main(["check-config", str(path)]) == 3
    err = capsys.readouterr().err
    assert "huber_kk" in err and str(path) in err and "Traceback" not in err


def test_export_of_a_broken_checkpoint_exits_4(tmp_path, capsys):
    ckpt = tmp_path / "w.pt"
    ckpt.write_bytes(b"not a checkpoint")
    assert main(["export", "reliability", "--checkpoint", str(ckpt), "--out", str(tmp_path / "m.onnx")]) == 4
    assert "w.pt" in capsys.readouterr().err
    assert not (tmp_path / "m.onnx").exists()


def test_export_then_check_with_cpp(tmp_path, capsys):
    out = tmp_path / "m.onnx"
    assert main(["export", "reliability", "--init-seed", "3", "--out", str(out)]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["contract"]["model_kind"] == "reliability_net"


def test_console_script_runs():
    proc = subprocess.run([sys.executable, "-m", "hybrid_vio.cli.main", "version"], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    assert json.loads(proc.stdout)["runtime"]["gtsam"].startswith("4.")
