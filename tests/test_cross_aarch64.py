"""The aarch64 (Jetson) build's scripts: consistent with each other (seconds, always run), and
the cross-built hvio-run answering under qemu-user where `make cross-aarch64` has been run
(skipped, saying why, on a machine without the cross toolchain, such as CI's fresh clone).
The cross build itself and its full checks are `make test-aarch64` (docs/deploy_jetson.md)."""

from __future__ import annotations

import json
import re
import shutil
import subprocess
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
SCRIPTS = [REPO / "tools/setup/cross_aarch64.sh", *sorted((REPO / "tools/cross").glob("*.sh"))]


def _bash_list(path: Path, pattern: str) -> list[str]:
    m = re.search(pattern, path.read_text(), re.S)
    assert m, f"{path}: no match for {pattern}"
    return m.group(1).split()


@pytest.mark.parametrize("script", SCRIPTS, ids=lambda p: p.name)
def test_cross_scripts_parse(script):
    subprocess.run(["bash", "-n", str(script)], check=True)


def test_package_leaves_out_exactly_what_the_vehicle_root_provides():
    """package.sh leaves glibc's libraries out of the tarball; check_package.sh's guest root
    holds glibc only: the two lists must agree, or the check would pass a package that a
    vehicle cannot load (or flag a library the package does bring)."""
    provided = set(_bash_list(REPO / "tools/cross/qemu.sh", r"for f in ([^;]*); do"))
    glibc_re = re.search(r"GLIBC_RE='\^\((.*)\)\$'", (REPO / "tools/cross/package.sh").read_text()).group(1)
    left_out = {name.replace("\\.", ".") for name in glibc_re.split("|")}
    assert provided <= left_out
    assert left_out - provided <= {"libutil.so.1", "libanl.so.1"}  # in glibc, unused by the runtime


def test_package_bundles_the_glibc_a_vehicle_root_holds():
    """bin/hvio-run.sh starts hvio-run with the packaged glibc instead of the vehicle's: the
    package must bring every glibc library a vehicle root provides, the loader first."""
    provided = _bash_list(REPO / "tools/cross/qemu.sh", r"for f in ([^;]*); do")
    bundled = _bash_list(REPO / "tools/cross/package.sh", r"for f in (ld-linux[^;]*); do")
    assert bundled == provided and bundled[0] == "ld-linux-aarch64.so.1"


def test_toolchain_names_the_compiler_the_setup_installs():
    toolchain = (REPO / "runtime_cpp/cmake/aarch64-linux-gnu.cmake").read_text()
    compiler = re.search(r"set\(CMAKE_CXX_COMPILER (\S+)\)", toolchain).group(1)
    packages = _bash_list(REPO / "tools/setup/cross_aarch64.sh", r"HOST_PACKAGES=\(([^)]*)\)")
    # Debian's cross compiler package is named after the program: g++-<triplet>.
    assert f"g++-{compiler.removesuffix('-g++')}" in packages


def test_cross_hvio_run_answers_under_qemu():
    hvio_run = REPO / "build/aarch64/hvio-run"
    env_file = REPO / "build/aarch64/cross.env"
    qemu = shutil.which("qemu-aarch64-static") or shutil.which("qemu-aarch64")
    if not (shutil.which("aarch64-linux-gnu-g++") and qemu and hvio_run.is_file() and env_file.is_file()):
        pytest.skip("no aarch64 cross build here (cross toolchain, qemu-user or build/aarch64 absent): make cross-aarch64")
    sysroot = dict(line.split("=", 1) for line in env_file.read_text().split())["SYSROOT"]
    out = subprocess.run([qemu, "-L", sysroot, str(hvio_run), "version"], check=True, capture_output=True, text=True, timeout=120)
    versions = json.loads(out.stdout)
    assert versions["gtsam"] == "4.1.1" and versions["hvio_runtime"], versions
    # ELF e_machine (offset 18, little-endian): 183 = EM_AARCH64.
    assert int.from_bytes(hvio_run.read_bytes()[18:20], "little") == 183
