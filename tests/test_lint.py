"""The linters the project says its code passes (pyproject.toml [tool.ruff], .clang-format) run as
part of the suite, so a change that breaks them is red."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

from tests.conftest import REPO_ROOT


def test_ruff_passes():
    ruff = Path(sys.executable).parent / "ruff"
    proc = subprocess.run([str(ruff), "check", "--output-format", "concise", str(REPO_ROOT)], capture_output=True, text=True, cwd=REPO_ROOT)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-1000:]


def test_ruff_format_passes():
    ruff = Path(sys.executable).parent / "ruff"
    proc = subprocess.run([str(ruff), "format", "--check", str(REPO_ROOT)], capture_output=True, text=True, cwd=REPO_ROOT)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-1000:]


def test_clang_format_passes():
    exe = shutil.which("clang-format")
    assert exe is not None, "clang-format is not installed: make setup (tools/setup/apt.sh) installs it"
    files = sorted(str(p) for d in ("runtime_cpp", "sim_cpp") for p in (REPO_ROOT / d).rglob("*") if p.suffix in (".h", ".cpp"))
    proc = subprocess.run([exe, "--dry-run", "--Werror", *files], capture_output=True, text=True, cwd=REPO_ROOT)
    assert proc.returncode == 0, proc.stderr[-3000:]
