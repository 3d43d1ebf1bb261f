"""Headless Debian Chromium for the report tests: a screenshot and the DOM after load, with the
page's console messages (flags as /work/.library polyglot notes: no network, fresh profile)."""

from __future__ import annotations

import shutil
import subprocess
import tempfile
from pathlib import Path

FLAGS = ("--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync", "--hide-scrollbars",
         "--enable-logging=stderr", "--v=0", "--virtual-time-budget=5000")
TIMEOUT_S = 120


def chromium() -> str:
    exe = shutil.which("chromium")
    assert exe is not None, "chromium is not installed: make setup (tools/setup/apt.sh) installs it"
    return exe


def _run(page: Path, *extra: str) -> subprocess.CompletedProcess:
    with tempfile.TemporaryDirectory(prefix="hvio-chromium-") as profile:
        return subprocess.run([chromium(), *FLAGS, f"--user-data-dir={profile}", *extra, page.resolve().as_uri()],
                              capture_output=True, text=True, timeout=TIMEOUT_S)


def console_messages(stderr: str) -> list[str]:
    """The page's console lines (errors, warnings, logs) from Chromium's log."""
    return [line for line in stderr.splitlines() if ":CONSOLE" in line]


def dump_dom(page: Path) -> tuple[str, list[str]]:
    """(the DOM after the load handlers ran, the page's console messages)."""
    proc = _run(page, "--dump-dom")
    assert proc.returncode == 0, proc.stderr[-2000:]
    return proc.stdout, console_messages(proc.stderr)


def screenshot(page: Path, png: Path, width: int = 1280, height: int = 2400) -> list[str]:
    """Writes ``png``; returns the page's console messages."""
    proc = _run(page, f"--screenshot={png}", f"--window-size={width},{height}")
    assert proc.returncode == 0 and png.is_file(), proc.stderr[-2000:]
    return console_messages(proc.stderr)


def ink_fraction(png: Path) -> float:
    """Share of pixels that differ from the most common colour: ~0 for a blank page."""
    import cv2
    import numpy as np

    img = cv2.imread(str(png), cv2.IMREAD_COLOR)
    assert img is not None, f"{png}: not a readable PNG"
    flat = img.reshape(-1, 3).astype(np.int64)
    code = (flat[:, 0] << 16) | (flat[:, 1] << 8) | flat[:, 2]
    top = int(np.argmax(np.bincount(code)))
    background = np.array([top >> 16, (top >> 8) & 255, top & 255])
    return float(np.mean(np.any(np.abs(flat - background) > 8, axis=1)))
