"""Streaming I/O benchmark (issue 3, acceptance 4).

Generates an N-minute 30 Hz stereo 640x480 sequence (cheap synthetic images, IMU 200 Hz,
pressure 10 Hz) as an ASL folder in a temporary directory outside the repository, then:
read ASL, convert ASL -> MCAP, read MCAP, convert MCAP -> ASL, check the round trip is
lossless (every PNG byte-identical, IMU csv identical). Each phase runs in its own process
so its peak RSS (ru_maxrss from wait4) is its own; it must stay under --max-rss-mb.

    .venv/bin/python bench/bench_io.py --minutes 10
"""

from __future__ import annotations

import argparse
import filecmp
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))


def _rig(width: int, height: int):
    import numpy as np

    from hybrid_vio.data.rig import CameraModel, ImuModel, PressureModel, Rig

    T0 = np.eye(4)
    T1 = np.eye(4)
    T1[0, 3] = 0.12
    cams = tuple(
        CameraModel(f"cam{k}", width, height, 400.0, 400.0, width / 2, height / 2, "radtan", (-0.1, 0.01, 0.0, 0.0), T, rate_hz=30.0)
        for k, T in enumerate((T0, T1))
    )
    return Rig("bench", cams, ImuModel(1.7e-4, 2e-3, 2e-5, 3e-3, 200.0), PressureModel(rate_hz=10.0))


def phase_generate(out: Path, minutes: float, width: int, height: int) -> dict:
    import numpy as np

    from hybrid_vio.data.messages import ImuSample, PressureSample, StereoFrame
    from hybrid_vio.io.asl import AslWriter

    rig = _rig(width, height)
    t0 = 1_600_000_000_000_000_000
    n_imu, n_cam, n_p = int(minutes * 60 * 200), int(minutes * 60 * 30), int(minutes * 60 * 10)
    y, x = np.mgrid[0:height, 0:width]
    base = ((x // 8 + y // 8) % 2 * 60 + (x * 255 // width) // 2).astype(np.uint8)  # checkerboard + ramp
    rng = np.random.default_rng(0)
    tile = rng.integers(0, 24, (120, 160), dtype=np.uint8)  # texture that PNG can still compress
    noise = np.tile(tile, (height // 120 + 1, width // 160 + 1))[:height, :width]
    i_imu = i_cam = i_p = 0
    with AslWriter(out, rig) as w:
        while i_cam < n_cam or i_imu < n_imu:
            t_imu = t0 + i_imu * 5_000_000
            t_cam = t0 + 1_000_000 + i_cam * 33_333_333
            t_p = t0 + 2_000_000 + i_p * 100_000_000
            if i_imu < n_imu and t_imu <= min(t_cam, t_p):
                w.write_imu(ImuSample(t_imu, rng.normal(0, 0.1, 3), rng.normal([0, 0, 9.81], 0.1, 3)))
                i_imu += 1
            elif i_p < n_p and t_p <= t_cam:
                w.write_pressure(PressureSample(t_p, 120000.0 + i_p, 1.8 + 1e-3 * i_p))
                i_p += 1
            elif i_cam < n_cam:
                left = np.roll(base, i_cam % width, axis=1) + noise
                w.write_frame(StereoFrame(t_cam, left, np.roll(left, -12, axis=1)))
                i_cam += 1
            else:
                i_imu = n_imu
    return {"imu": n_imu, "stereo_frames": n_cam, "pressure": n_p}


def _du(path: Path) -> int:
    if path.is_file():
        return path.stat().st_size
    return sum(p.stat().st_size for p in path.rglob("*") if p.is_file())


def phase_read(src: Path) -> dict:
    from hybrid_vio.io import open_sequence

    seq = open_sequence(src)
    n = 0
    for _ in seq.iter_messages():  # images decoded, as the estimator gets them
        n += 1
    return {"messages": n}


def phase_convert(src: Path, dst: Path, to: str) -> dict:
    import dataclasses

    from hybrid_vio.io import open_sequence
    from hybrid_vio.io.convert import convert

    stats = convert(open_sequence(src), dst, to)
    return {"messages": stats.messages, "stats": dataclasses.asdict(stats)}


def run_phase(args: list[str]) -> tuple[dict, float, float]:
    """(result, seconds, peak RSS in MB) of one phase in a child process."""
    t0 = time.perf_counter()
    proc = subprocess.Popen([sys.executable, __file__, "--phase", *args], stdout=subprocess.PIPE, cwd=REPO)
    out = proc.stdout.read()
    _, status, usage = os.wait4(proc.pid, 0)
    proc.returncode = os.waitstatus_to_exitcode(status)
    seconds = time.perf_counter() - t0
    if proc.returncode != 0:
        raise SystemExit(f"phase {args[0]} failed with exit code {proc.returncode}")
    return json.loads(out.decode().strip().splitlines()[-1]), seconds, usage.ru_maxrss / 1024.0


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--minutes", type=float, default=10.0)
    ap.add_argument("--width", type=int, default=640)
    ap.add_argument("--height", type=int, default=480)
    ap.add_argument("--workdir", help="where to put the generated data (default: a new folder in $TMPDIR)")
    ap.add_argument("--keep", action="store_true", help="keep the generated data")
    ap.add_argument("--max-rss-mb", type=float, default=1024.0)
    ap.add_argument("--phase", nargs="+", help=argparse.SUPPRESS)
    a = ap.parse_args()
    if a.phase:
        name, *rest = a.phase
        if name == "generate":
            res = phase_generate(Path(rest[0]), float(rest[1]), int(rest[2]), int(rest[3]))
        elif name == "read":
            res = phase_read(Path(rest[0]))
        else:
            res = phase_convert(Path(rest[0]), Path(rest[1]), rest[2])
        print(json.dumps(res))
        return 0

    work = Path(a.workdir or tempfile.mkdtemp(prefix="hvio_bench_io_"))
    if REPO in work.resolve().parents:
        raise SystemExit(f"--workdir {work} is inside the repository; use a folder outside it")
    work.mkdir(parents=True, exist_ok=True)
    asl, mcap, back = work / "asl", work / "seq.mcap", work / "back"
    for p in (asl, back):
        shutil.rmtree(p, ignore_errors=True)
    mcap.unlink(missing_ok=True)
    print(f"hvio bench_io: {a.minutes:g} min, stereo {a.width}x{a.height} @ 30 Hz, IMU 200 Hz, pressure 10 Hz; data in {work}")
    rows, ok = [], True
    try:
        gen, s, rss = run_phase(["generate", str(asl), str(a.minutes), str(a.width), str(a.height)])
        print(f"  generate            {s:8.1f} s  peak RSS {rss:7.1f} MB  ({gen}, ASL {_du(asl) / 1e6:.0f} MB)")
        for label, args, size_of in (
            ("read ASL (decoded)", ["read", str(asl)], asl),
            ("convert ASL->MCAP", ["convert", str(asl), str(mcap), "mcap"], asl),
            ("read MCAP (decoded)", ["read", str(mcap)], mcap),
            ("convert MCAP->ASL", ["convert", str(mcap), str(back), "asl"], mcap),
        ):
            res, s, rss = run_phase(args)
            mb = _du(size_of) / 1e6
            passed = rss < a.max_rss_mb
            ok &= passed
            rows.append(
                {
                    "phase": label,
                    "seconds": s,
                    "messages": res["messages"],
                    "msgs_per_s": res["messages"] / s,
                    "input_mb": mb,
                    "mb_per_s": mb / s,
                    "peak_rss_mb": rss,
                }
            )
            print(
                f"  {label:19s} {s:8.1f} s  {res['messages'] / s:9.0f} msg/s  {mb / s:7.1f} MB/s  "
                f"peak RSS {rss:7.1f} MB  {'ok' if passed else 'OVER LIMIT'}"
            )
        t0 = time.perf_counter()
        lossless = True
        for cam in ("cam0", "cam1"):
            names = sorted(os.listdir(asl / "mav0" / cam / "data"))
            _, mismatch, errors = filecmp.cmpfiles(asl / "mav0" / cam / "data", back / "mav0" / cam / "data", names, shallow=False)
            lossless &= bool(names) and not mismatch and not errors
        for rel in ("imu0/data.csv", "pressure0/data.csv", "cam0/data.csv", "cam1/data.csv"):
            lossless &= filecmp.cmp(asl / "mav0" / rel, back / "mav0" / rel, shallow=False)
        print(
            f"  round trip ASL->MCAP->ASL byte-identical: {lossless} ({time.perf_counter() - t0:.1f} s to check); "
            f"MCAP {_du(mcap) / 1e6:.0f} MB"
        )
        ok &= lossless
        print(f"  peak RSS limit {a.max_rss_mb:.0f} MB: {'PASS' if ok else 'FAIL'}")
    finally:
        if not a.keep and not a.workdir:
            shutil.rmtree(work, ignore_errors=True)
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
