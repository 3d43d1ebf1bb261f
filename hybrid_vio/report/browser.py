"""A report opened in headless Chromium (Debian's ``chromium``, installed by tools/setup/apt.sh):
a screenshot, the DOM after the page's load handlers ran, and the page's console messages.
Offline flags (no background networking, a fresh profile per call), so it runs on a machine
without network. Used by the report tests and to make the picture in docs/survey.md:

    python -m hybrid_vio.report.browser runs/demo/survey/report.html report.png [WIDTH HEIGHT]
"""

from __future__ import annotations

import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

from hybrid_vio.errors import InputError, RuntimeFailure

FLAGS = (
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--hide-scrollbars",
    "--enable-logging=stderr",
    "--v=0",
    "--virtual-time-budget=5000",
)
TIMEOUT_S = 120
WINDOW_EXTRA_PX = 200


def chromium() -> str:
    exe = shutil.which("chromium")
    if exe is None:
        raise RuntimeFailure("chromium is not installed: make setup (tools/setup/apt.sh) installs it")
    return exe


def _run(page: Path, *extra: str) -> subprocess.CompletedProcess:
    page = Path(page)
    if not page.is_file():
        raise InputError(f"{page}: no such page")
    with tempfile.TemporaryDirectory(prefix="hvio-chromium-") as profile:
        proc = subprocess.run(
            [chromium(), *FLAGS, f"--user-data-dir={profile}", *extra, page.resolve().as_uri()],
            capture_output=True,
            text=True,
            timeout=TIMEOUT_S,
        )
    if proc.returncode != 0:
        raise RuntimeFailure(f"chromium exited with {proc.returncode} on {page}: {proc.stderr[-1000:]}")
    return proc


def console_messages(stderr: str) -> list[str]:
    """The page's console lines (errors, warnings, logs) from Chromium's log."""
    return [line for line in stderr.splitlines() if ":CONSOLE" in line]


def dump_dom(page: Path) -> tuple[str, list[str]]:
    """(the DOM after the load handlers ran, the page's console messages)."""
    proc = _run(page, "--dump-dom")
    return proc.stdout, console_messages(proc.stderr)


def screenshot(page: Path, png: Path, width: int = 1280, height: int = 2400) -> list[str]:
    """Writes ``png``; returns the page's console messages."""
    import cv2

    png = Path(png).resolve()
    # headless Chromium paints a viewport somewhat shorter than the window it is given and fills
    # the rest with the page background: ask for more, keep the top ``height`` rows
    proc = _run(page, f"--screenshot={png}", f"--window-size={width},{height + WINDOW_EXTRA_PX}")
    img = cv2.imread(str(png), cv2.IMREAD_COLOR) if png.is_file() else None
    if img is None:
        raise RuntimeFailure(f"chromium wrote no screenshot {png}: {proc.stderr[-1000:]}")
    if not cv2.imwrite(str(png), img[:height]):
        raise RuntimeFailure(f"{png}: cannot write the cropped screenshot")
    return console_messages(proc.stderr)


def ink_fraction(png: Path) -> float:
    """Share of pixels that differ from the most common colour: ~0 for a blank page."""
    import cv2
    import numpy as np

    img = cv2.imread(str(png), cv2.IMREAD_COLOR)
    if img is None:
        raise InputError(f"{png}: not a readable PNG")
    flat = img.reshape(-1, 3).astype(np.int64)
    code = (flat[:, 0] << 16) | (flat[:, 1] << 8) | flat[:, 2]
    top = int(np.argmax(np.bincount(code)))
    background = np.array([top >> 16, (top >> 8) & 255, top & 255])
    return float(np.mean(np.any(np.abs(flat - background) > 8, axis=1)))


if __name__ == "__main__":
    args = sys.argv[1:]
    if len(args) not in (2, 4):
        sys.exit("usage: python -m hybrid_vio.report.browser PAGE.html OUT.png [WIDTH HEIGHT]")
    size = (int(args[2]), int(args[3])) if len(args) == 4 else (1280, 2400)
    for line in screenshot(Path(args[0]), Path(args[1]), *size):
        print(line, file=sys.stderr)
    print(f"{args[1]}: {ink_fraction(Path(args[1])):.2f} of the pixels are not background")
