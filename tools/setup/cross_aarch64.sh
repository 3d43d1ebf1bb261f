#!/usr/bin/env bash
# make cross-aarch64: the C++ runtime (library, hvio-run, gtests) for aarch64, built on this
# x86_64 Debian 12 machine. Idempotent; slow parts cached in $HVIO_CACHE like the native build:
#   cross compiler + qemu-user  Debian's g++-aarch64-linux-gnu, qemu-user-static (host amd64
#                               packages; refused if apt would remove or upgrade anything)
#   arm64 sysroot               tools/cross/sysroot.sh (Debian arm64 .debs, unpacked)
#   GTSAM 4.1.1                 tools/setup/gtsam.sh, same sdist, with the aarch64 toolchain
#   ONNX Runtime (aarch64)      tools/cross/onnxruntime_aarch64.sh (the PyPI wheel's library)
# Output: build/aarch64 (ctest there runs the gtests under qemu-user: make test-aarch64).
source "$(dirname "${BASH_SOURCE[0]}")/common.sh"
cd "$REPO_ROOT"
t0=$SECONDS
TOOLCHAIN="$REPO_ROOT/runtime_cpp/cmake/aarch64-linux-gnu.cmake"
HOST_PACKAGES=(g++-aarch64-linux-gnu qemu-user-static)

install_host_tools() {
  local missing=() p plan
  for p in "${HOST_PACKAGES[@]}"; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
  done
  ((${#missing[@]})) || return 0
  local SUDO=""; [[ $(id -u) -eq 0 ]] || SUDO="sudo"
  $SUDO apt-get update -q >&2
  # The native build depends on the host's packages: only new packages may come in.
  plan="$(apt-get -s install --no-install-recommends "${missing[@]}")"
  if grep -Eq '^(Remv|Inst [^ ]+ \[)' <<<"$plan"; then
    grep -E '^(Remv|Inst [^ ]+ \[)' <<<"$plan" >&2
    log "cross toolchain: apt would remove or upgrade the host packages above; install ${missing[*]} by hand"
    exit 1
  fi
  log "cross toolchain: apt installing ${missing[*]}"
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -q --no-install-recommends "${missing[@]}" >&2
}

install_host_tools
SYSROOT="$(bash tools/cross/sysroot.sh)"
# GTSAM is keyed on the versions of what it links (glibc, libstdc++, Boost, Eigen), not on the
# whole sysroot: a library only the runtime adds, or a point update, must not rebuild GTSAM.
gtsam_inputs_id() {
  local root="$1" lib="$1/usr/lib/aarch64-linux-gnu"
  { grep -aom1 'release version [0-9.]*' "$root/lib/aarch64-linux-gnu/libc.so.6"
    readlink "$lib/libstdc++.so.6"
    (cd "$lib" && ls libboost_*.so.1.*.*)
    grep -E '#define EIGEN_(WORLD|MAJOR|MINOR)_VERSION' "$root/usr/include/eigen3/Eigen/src/Core/util/Macros.h"
  } | sha256sum | cut -c1-12
}
CROSS_ID="$(aarch64-linux-gnu-g++ -dumpfullversion) sysroot-libs-$(gtsam_inputs_id "$SYSROOT") $(sha256sum "$TOOLCHAIN" | cut -c1-12)"
GTSAM_PREFIX="$(HVIO_GTSAM_CROSS_ARGS="-DCMAKE_TOOLCHAIN_FILE=$TOOLCHAIN -DHVIO_AARCH64_SYSROOT=$SYSROOT" \
  HVIO_GTSAM_CROSS_ID="$CROSS_ID" bash tools/setup/gtsam.sh)"
ORT_HEADERS="$(bash tools/setup/onnxruntime_sdk.sh)"
ORT_AARCH64="$(bash tools/cross/onnxruntime_aarch64.sh)"
ORT_LIB="$(basename "$(ls "$ORT_AARCH64"/libonnxruntime.so.*)")"
BUILD="$REPO_ROOT/build/aarch64"
mkdir -p "$REPO_ROOT/build"
exec 9>"$REPO_ROOT/build/.aarch64.lock"; flock 9  # one cross build of this tree at a time
log "C++ runtime (aarch64): configure + build in build/aarch64"
export CCACHE_DIR="$HVIO_CACHE/ccache" CCACHE_BASEDIR="$REPO_ROOT" CCACHE_NOHASHDIR=1
LAUNCHER=(); command -v ccache >/dev/null && LAUNCHER=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache)
# ONNX Runtime by file name: dlopen() searches hvio-run's RPATH, which is the cache folder in the
# build tree and $ORIGIN/../lib once packaged. No Python extension or simulator for the target.
# Tests are listed when ctest runs (PRE_TEST), not after linking: under qemu on a busy machine
# the listing can outlast gtest_discover_tests' timeout.
cmake -S runtime_cpp -B "$BUILD" -G Ninja -DCMAKE_BUILD_TYPE=Release \
  -DCMAKE_TOOLCHAIN_FILE="$TOOLCHAIN" -DHVIO_AARCH64_SYSROOT="$SYSROOT" \
  -DHVIO_AARCH64_EXTRA_ROOTS="$GTSAM_PREFIX;$ORT_HEADERS" -DCMAKE_PREFIX_PATH="$GTSAM_PREFIX" \
  -DONNXRUNTIME_ROOT="$ORT_HEADERS" -DHVIO_DEFAULT_ORT_LIBRARY="$ORT_LIB" -DCMAKE_BUILD_RPATH="$ORT_AARCH64" \
  -DCMAKE_INSTALL_RPATH='$ORIGIN/../lib' -DCMAKE_INSTALL_RPATH_USE_LINK_PATH=OFF \
  -DHVIO_BUILD_PYTHON=OFF -DHVIO_BUILD_SIM=OFF -DCMAKE_GTEST_DISCOVER_TESTS_DISCOVERY_MODE=PRE_TEST \
  "${LAUNCHER[@]}" >"$BUILD.configure.log" 2>&1 \
  || { cat "$BUILD.configure.log" >&2; exit 1; }
cmake --build "$BUILD" -j "${HVIO_JOBS:-$(nproc)}" >&2
file -b "$BUILD/hvio-run" | grep -q 'ARM aarch64' || { log "build/aarch64/hvio-run is not an aarch64 binary"; exit 1; }
# The simulator's kernels are a host tool (not in the package), but their AVX2 paths must keep
# the portable fallback: compiled here for aarch64, where only that fallback exists.
mkdir -p "$BUILD/sim-check"
for src in sim_cpp/src/*.cpp; do
  aarch64-linux-gnu-g++ --sysroot="$SYSROOT" -std=c++17 -O3 -fno-math-errno -Wall -Wextra -Wno-unused-parameter \
    -Wno-psabi -Isim_cpp/include -c "$src" -o "$BUILD/sim-check/$(basename "$src" .cpp).o"
done
if aarch64-linux-gnu-nm -C "$BUILD"/sim-check/*.o | grep -i avx >&2; then
  log "simulator kernels: AVX symbols in the aarch64 objects"; exit 1
fi
# Where tools/cross/package.sh and the qemu checks find the target's pieces.
cat >"$BUILD/cross.env" <<ENV
SYSROOT=$SYSROOT
GTSAM_PREFIX=$GTSAM_PREFIX
ORT_AARCH64=$ORT_AARCH64
ORT_LIB=$ORT_LIB
ENV
log "aarch64 build complete in $((SECONDS - t0)) s (build/aarch64)"
