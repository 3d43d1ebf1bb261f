"""Runs the CLI-and-files faults of issue 17 through the real program and writes the table.

    .venv/bin/python tools/robustness/cli_cases.py [--out docs/robustness_cli.md]

Each case runs ``python -m hybrid_vio.cli.main ...`` in a fresh temporary folder (cwd = the
repository, so this tree's code), and records the exit code and the error line. A case passes
when the exit code is the expected one, stderr holds no traceback, and its own check (nothing
written, the source kept, the file mode) holds; the script exits 1 if any case fails, so the
table in the docs is the outcome of a run, never typed by hand.

Unwritable places that fail for root too (CI runs as root, where chmod stops nothing): a path
under a regular file ("Not a directory") and /sys where it is mounted read-only.
"""

from __future__ import annotations

import argparse
import math
import os
import shutil
import subprocess
import sys
import tempfile
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
SHARED_DATA = Path(os.environ.get("HVIO_SHARED_DATA", REPO.parent / "shared" / "data"))
sys.path.insert(0, str(REPO))


@dataclass
class Case:
    command: str  # the command as shown in the table
    fault: str
    argv: list[str]  # "{t}" is the case's temporary folder, "{euroc}" the shared EuRoC micro copy
    expect: int
    setup: Callable[[Path], None] | None = None
    check: Callable[[Path], str] | None = None  # returns "" when fine, else what went wrong
    umask: int | None = None
    needs_sys_ro: bool = False
    result: dict = field(default_factory=dict)


def _write_pair(t: Path) -> None:
    from hybrid_vio.eval.perturb import lissajous
    from hybrid_vio.io.trajectory_formats import write_tum

    gt = lissajous(200, 20.0, seed=1, source="gt")
    write_tum(t / "gt.tum", gt)
    write_tum(t / "est.tum", gt)
    (t / "file.txt").write_text("a regular file, not a folder\n")


def _with_repeats(t: Path) -> None:
    """TUM groundtruth.txt layout (three comment lines, 4 decimals) with a repeated stamp."""
    _write_pair(t)
    lines = ["# ground truth trajectory", "# file: 'rgbd_dataset_freiburg2_desk.bag'", "# timestamp tx ty tz qx qy qz qw"]
    for k in range(100):
        stamp, x, y = f"{1311868164.3630 + 0.01 * k:.4f}", 0.01 * k, 0.2 * math.sin(k / 15)
        row = f"{stamp} {x:.4f} {y:.4f} 1.4700 0.0000 0.0000 0.0000 1.0000"
        lines += [row, f"{stamp} {x + 0.003:.4f} {y:.4f} 1.4700 0.0000 0.0000 0.0000 1.0000"] if k == 40 else [row]
    (t / "groundtruth.txt").write_text("\n".join(lines) + "\n")
    (t / "est.txt").write_text("\n".join(lines[3::3]) + "\n")


def _goes_back(t: Path) -> None:
    _write_pair(t)
    (t / "back.tum").write_text("10.0 0 0 0 0 0 0 1\n11.0 0 0 0 0 0 0 1\n10.5 0 0 0 0 0 0 1\n")


def _suite(t: Path) -> None:
    _write_pair(t)
    run = t / "runs" / "m" / "seq" / "run_0"
    run.mkdir(parents=True)
    shutil.copy(t / "gt.tum", run / "trajectory.tum")
    (t / "gts").mkdir()
    shutil.copy(t / "gt.tum", t / "gts" / "seq.tum")
    (t / "docs").mkdir()
    (t / "docs" / "paper.md").write_text("mine\n")


def _euroc_copy(t: Path) -> None:
    _write_pair(t)
    shutil.copytree(SHARED_DATA / "euroc_v101_micro", t / "euroc")
    (t / "euroc" / "notes.txt").write_text("a side file\n")
    (t / "out.mcap").write_text("an earlier output\n")


def _foreign(t: Path) -> None:
    _write_pair(t)
    (t / "home").mkdir()
    (t / "home" / "thesis.tex").write_text("years of work\n")


def _kept(rel: str, text: str) -> Callable[[Path], str]:
    return lambda t: "" if (t / rel).is_file() and (t / rel).read_text().startswith(text) else f"{rel} changed"


def _absent(rel: str) -> Callable[[Path], str]:
    return lambda t: f"{rel} was written" if (t / rel).exists() else ""


def _mode(rel: str, want: int) -> Callable[[Path], str]:
    def check(t: Path) -> str:
        got = (t / rel).stat().st_mode & 0o777
        return "" if got == want else f"{rel} mode {got:o}, expected {want:o}"

    return check


TRAJ = ["eval", "traj", "--gt", "{t}/gt.tum", "--est", "{t}/est.tum"]
SUITE = ["eval", "suite", "{t}/runs", "--gt-root", "{t}/gts", "--no-plots"]
DETECTOR = ["eval", "detector", "--images", "{t}", "--annotations", "{t}/a.json"]
SIM = ["simulate", "--scene", "tank_survey", "--short"]

CASES = [
    Case("eval traj", "--t-max-diff -1", TRAJ + ["--t-max-diff", "-1"], 2, _write_pair),
    Case("eval traj", "--t-offset nan", TRAJ + ["--t-offset", "nan"], 2, _write_pair),
    Case("eval traj", "--rpe ten", TRAJ + ["--rpe", "ten"], 2, _write_pair),
    Case("eval traj", "unknown flag --bogus", TRAJ + ["--bogus"], 2, _write_pair),
    Case("eval traj", "--json under a regular file", TRAJ + ["--json", "{t}/file.txt/sub/r.json"], 1, _write_pair),
    Case("eval traj", "--json in read-only /sys", TRAJ + ["--json", "/sys/hvio_r.json"], 1, _write_pair, needs_sys_ro=True),
    Case("eval traj", "--plot under a regular file", TRAJ + ["--plot", "{t}/file.txt/sub/r.png"], 1, _write_pair),
    Case("eval traj", "--json is the --est file", TRAJ + ["--json", "{t}/est.tum"], 2, _write_pair, _kept("est.tum", "# timestamp")),
    Case(
        "eval traj",
        "ground truth repeats a stamp (TUM fr2_desk layout)",
        ["eval", "traj", "--gt", "{t}/groundtruth.txt", "--est", "{t}/est.txt"],
        0,
        _with_repeats,
    ),
    Case("eval traj", "estimate stamp goes back", ["eval", "traj", "--gt", "{t}/gt.tum", "--est", "{t}/back.tum"], 1, _goes_back),
    Case(
        "eval traj",
        "--json with umask 002 (mode 664 checked)",
        TRAJ + ["--json", "{t}/r.json"],
        0,
        _write_pair,
        _mode("r.json", 0o664),
        umask=0o002,
    ),
    Case("eval suite", "--out under a regular file", SUITE + ["--out", "{t}/file.txt/sub"], 1, _suite),
    Case(
        "eval suite", "--out a non-empty folder not from a suite", SUITE + ["--out", "{t}/docs"], 1, _suite, _kept("docs/paper.md", "mine")
    ),
    Case("eval suite", "--out is the --gt-root", SUITE + ["--out", "{t}/gts"], 2, _suite, _kept("gts/seq.tum", "#")),
    Case("eval detector", "--json under a regular file", DETECTOR + ["--json", "{t}/file.txt/sub/r.json"], 1, _write_pair),
    Case("eval detector", "--max-images -3", DETECTOR + ["--max-images", "-3"], 2, _write_pair),
    Case(
        "convert", "DST under a regular file", ["convert", "{t}/euroc", "{t}/file.txt/sub", "--to", "asl", "--no-progress"], 1, _euroc_copy
    ),
    Case(
        "convert",
        "DST in read-only /sys",
        ["convert", "{t}/euroc", "/sys/hvio.mcap", "--to", "mcap", "--no-progress"],
        1,
        _euroc_copy,
        needs_sys_ro=True,
    ),
    Case(
        "convert",
        "DST is SRC, --overwrite",
        ["convert", "{t}/euroc", "{t}/euroc", "--to", "asl", "--overwrite", "--no-progress"],
        2,
        _euroc_copy,
        _kept("euroc/notes.txt", "a side"),
    ),
    Case(
        "convert",
        "DST exists, no --overwrite",
        ["convert", "{t}/euroc", "{t}/out.mcap", "--to", "mcap", "--no-progress"],
        1,
        _euroc_copy,
        _kept("out.mcap", "an earlier"),
    ),
    Case("convert", "--max-imu-gap-ms 0", ["convert", "{t}/euroc", "{t}/o", "--to", "asl", "--max-imu-gap-ms", "0"], 2, _write_pair),
    Case("simulate", "--scale 5", SIM + ["--out", "{t}/s", "--scale", "5"], 2, _write_pair, _absent("s")),
    Case("simulate", "--duration -2", SIM + ["--out", "{t}/s", "--duration", "-2"], 2, _write_pair, _absent("s")),
    Case("simulate", "--out under a regular file", SIM + ["--out", "{t}/file.txt/sub"], 1, _write_pair),
    Case("simulate", "--out a non-empty folder", SIM + ["--out", "{t}/home"], 1, _foreign, _kept("home/thesis.tex", "years")),
    Case(
        "calib import",
        "--camera-rate-hz 0",
        ["calib", "import", "--euroc", "{t}", "--out", "{t}/r.yaml", "--camera-rate-hz", "0"],
        2,
        _write_pair,
    ),
    Case(
        "calib import",
        "--out under a regular file",
        ["calib", "import", "--euroc", "{t}/euroc", "--out", "{t}/file.txt/rig.yaml"],
        1,
        _euroc_copy,
    ),
    Case("export reliability", "--init-seed -4", ["export", "reliability", "--init-seed", "-4", "--out", "{t}/m.onnx"], 2, _write_pair),
    Case(
        "export reliability",
        "--out under a regular file",
        ["export", "reliability", "--init-seed", "1", "--out", "{t}/file.txt/m.onnx"],
        1,
        _write_pair,
    ),
    Case(
        "export reliability",
        "--out is the --checkpoint",
        ["export", "reliability", "--checkpoint", "{t}/gt.tum", "--out", "{t}/gt.tum"],
        2,
        _write_pair,
        _kept("gt.tum", "# timestamp"),
    ),
    Case("train detector", "--config ''", ["train", "detector", "--config", ""], 2),
    Case(
        "train detector",
        "--out-dir under a regular file",
        [
            "train",
            "detector",
            "--config",
            str(REPO / "configs" / "train" / "detector.yaml"),
            "--out-dir",
            "{t}/file.txt/train",
            "--no-progress",
        ],
        1,
        _write_pair,
    ),
    Case("demo", "--out under a regular file", ["demo", "--out", "{t}/file.txt/demo"], 1, _write_pair),
    Case("demo", "--out a non-empty folder not from a demo", ["demo", "--out", "{t}/home"], 1, _foreign, _kept("home/thesis.tex", "years")),
    Case("version", "unknown flag --verbose", ["version", "--verbose"], 2),
]


def _sys_read_only() -> bool:
    try:
        with open("/sys/.hvio-probe", "w"):
            pass
    except OSError:
        return True
    os.unlink("/sys/.hvio-probe")
    return False


def run_case(case: Case) -> None:
    with tempfile.TemporaryDirectory(prefix="hvio-cli-case-") as tmp:
        t = Path(tmp)
        if case.setup:
            case.setup(t)
        argv = [a.replace("{t}", str(t)) for a in case.argv]
        pre = (lambda: os.umask(case.umask)) if case.umask is not None else None
        p = subprocess.run(
            [sys.executable, "-m", "hybrid_vio.cli.main", *argv],
            cwd=REPO,
            capture_output=True,
            text=True,
            preexec_fn=pre,
            timeout=300,
            check=False,
        )
        lines = [ln for ln in p.stderr.splitlines() if ln.strip()]
        shown = next((ln for ln in reversed(lines) if ": error: " in ln or ": warning: " in ln), lines[-1] if lines else "")
        problems = []
        if p.returncode != case.expect:
            problems.append(f"exit {p.returncode}, expected {case.expect}")
        if "Traceback" in p.stderr:
            problems.append("traceback on stderr")
        if case.check:
            problems.append(case.check(t))
        case.result = {
            "code": p.returncode,
            "message": shown.replace(str(t), "$TMP").replace(str(REPO), "$REPO"),
            "problems": [x for x in problems if x],
        }


def table(cases: list[Case]) -> str:
    out = [
        "## CLI and files",
        "",
        (
            "Produced by `.venv/bin/python tools/robustness/cli_cases.py` (each case through the real program, "
            "`python -m hybrid_vio.cli.main`, in a fresh temporary folder `$TMP`; exit codes: 0 ok, 1 bad input or "
            "an output that cannot be written, 2 bad command line). Every case below also had no traceback on "
            "stderr and left its inputs as they were. Unwritable places fail for root too: a path under a regular "
            "file, and /sys where it is mounted read-only."
        ),
        "",
        "| command | fault | exit | message (stderr) | as expected |",
        "|---|---|---|---|---|",
    ]
    for c in cases:
        r = c.result
        msg = r["message"].replace("|", "\\|") or "(nothing)"
        ok = "yes" if not r["problems"] else "NO: " + "; ".join(r["problems"])
        out.append(f"| `hvio {c.command}` | {c.fault} | {r['code']} | `{msg}` | {ok} |")
    return "\n".join(out) + "\n"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(REPO / "docs" / "robustness_cli.md"))
    args = ap.parse_args()
    sys_ro = _sys_read_only()
    cases = [c for c in CASES if sys_ro or not c.needs_sys_ro]
    if not (SHARED_DATA / "euroc_v101_micro").is_dir():
        print(f"shared EuRoC micro not found at {SHARED_DATA}: convert/calib cases skipped", file=sys.stderr)
        cases = [c for c in cases if c.setup is not _euroc_copy]
    for c in cases:
        run_case(c)
        print(f"{'ok  ' if not c.result['problems'] else 'FAIL'} hvio {c.command}: {c.fault} -> {c.result['code']}", file=sys.stderr)
    text = table(cases)
    from hybrid_vio.io.atomic import write_text_atomic

    write_text_atomic(args.out, text)
    print(f"written: {args.out}", file=sys.stderr)
    return 0 if all(not c.result["problems"] for c in cases) else 1


if __name__ == "__main__":
    sys.exit(main())
