"""Ctrl-C on a long run (issue #17): `hvio run` and `hvio-run run` stop within a second, exit
130, and leave a run folder whose run.json says interrupted and whose streams keep their
.partial names (nothing that looks complete), also when they were started with SIGINT ignored
(a shell's background job)."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time

import pytest

from hybrid_vio.runtime import hvio_run_path
from tests.conftest import REPO_ROOT


@pytest.mark.parametrize("program", ["hvio", "hvio-run"])
def test_ctrl_c_stops_a_run_within_a_second(tank_survey_20s, tmp_path, program):
    out = tmp_path / "run"
    config = REPO_ROOT / "configs" / "runtime" / "tank_survey.yaml"
    head = [sys.executable, "-m", "hybrid_vio.cli.main"] if program == "hvio" else [hvio_run_path()]
    proc = subprocess.Popen(
        head + ["run", "--seq", str(tank_survey_20s), "--config", str(config), "--out", str(out)],
        cwd=REPO_ROOT,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        # Started as a shell starts a background job (SIGINT ignored): the run must still stop.
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_IGN),
    )
    # Into the run: its streams exist in the staged folder once the pipeline runs (a fixed delay
    # can land while the CLI is still importing on a loaded machine).
    deadline = time.monotonic() + 60.0
    while not any(tmp_path.glob(".run.partial-*/trajectory.tum.partial")) and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.05)
    time.sleep(0.5)
    assert proc.poll() is None, "the run ended before it could be interrupted"
    t0 = time.perf_counter()
    proc.send_signal(signal.SIGINT)
    proc.wait(timeout=10)
    assert time.perf_counter() - t0 < 1.0
    assert proc.returncode == 130, proc.stderr.read()
    info = json.loads((out / "run.json").read_text())
    assert info["status"] == "failed" and any("interrupted" in r for r in info["reasons"]), info["reasons"]
    assert not (out / "trajectory.tum").exists() and (out / "trajectory.tum.partial").exists()
