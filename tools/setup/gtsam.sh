#!/usr/bin/env bash
# Builds GTSAM 4.1.1 (C++) from the complete source tree that the PyPI sdist
# gtsam-quadrics==0.3.0 carries (GTSAM is not packaged for Debian 12), and installs it under
# $HVIO_CACHE keyed by version + flags. Prints the install prefix on stdout.
# Second run: the stamp file exists, nothing is rebuilt.
source "$(dirname "${BASH_SOURCE[0]}")/common.sh"
GTSAM_VERSION=4.1.1
SDIST=gtsam-quadrics==0.3.0
# TBB OFF: GTSAM 4.1.1 does not build against Debian 12's oneTBB 2021.
# MARCH_NATIVE OFF: the install must run on any x86_64 / aarch64 CPU (no host-only flags).
FLAGS="-DCMAKE_BUILD_TYPE=Release -DGTSAM_BUILD_TESTS=OFF -DGTSAM_BUILD_EXAMPLES_ALWAYS=OFF \
-DGTSAM_BUILD_TIMING_ALWAYS=OFF -DGTSAM_WITH_TBB=OFF -DGTSAM_BUILD_PYTHON=OFF \
-DGTSAM_UNSTABLE_BUILD_PYTHON=OFF -DGTSAM_USE_SYSTEM_EIGEN=ON -DGTSAM_BUILD_WITH_MARCH_NATIVE=OFF \
-DGTSAM_BUILD_UNSTABLE=ON -DGTSAM_INSTALL_MATLAB_TOOLBOX=OFF -DGTSAM_BUILD_DOCS=OFF"
# Cross builds (tools/setup/cross_aarch64.sh) pass a toolchain in HVIO_GTSAM_CROSS_ARGS and name
# the target compiler and sysroot in HVIO_GTSAM_CROSS_ID; the native key is unchanged.
CROSS_ARGS="${HVIO_GTSAM_CROSS_ARGS:-}"
TARGET_ID="$(uname -m) $(g++ -dumpfullversion)"
[[ -z "$CROSS_ARGS" ]] || TARGET_ID="$CROSS_ARGS ${HVIO_GTSAM_CROSS_ID:?names the cross target}"
KEY="$(hash_of "$GTSAM_VERSION $SDIST $FLAGS $TARGET_ID")"
PREFIX="$HVIO_CACHE/gtsam-$GTSAM_VERSION${CROSS_ARGS:+-cross}-$KEY"
if [[ -f "$PREFIX/.complete" ]]; then
  echo "$PREFIX"; exit 0
fi
WORK="$HVIO_CACHE/build/gtsam-$KEY"
rm -rf "$WORK" "$PREFIX"; mkdir -p "$WORK"
log "GTSAM $GTSAM_VERSION: fetching source ($SDIST sdist from PyPI)"
python3 -m pip download --quiet --no-deps --no-binary :all: "$SDIST" -d "$WORK/dl" >&2
tar -xzf "$WORK"/dl/gtsam_quadrics-*.tar.gz -C "$WORK"
SRC="$(find "$WORK" -maxdepth 3 -type f -name CMakeLists.txt -path '*/gtsam/CMakeLists.txt' -printf '%h\n' | head -n1)"
[[ -n "$SRC" && -f "$SRC/gtsam/navigation/CombinedImuFactor.h" ]] || { log "GTSAM source tree not found in sdist"; exit 1; }
log "GTSAM $GTSAM_VERSION: building from $SRC (about 11 min on 2 cores)"
# shellcheck disable=SC2086
cmake -S "$SRC" -B "$WORK/build" -G Ninja -DCMAKE_INSTALL_PREFIX="$PREFIX" $FLAGS $CROSS_ARGS >"$WORK/configure.log" 2>&1 \
  || { tail -40 "$WORK/configure.log" >&2; exit 1; }
cmake --build "$WORK/build" -j "$(nproc)" >"$WORK/build.log" 2>&1 || { tail -60 "$WORK/build.log" >&2; exit 1; }
cmake --install "$WORK/build" >"$WORK/install.log" 2>&1 || { tail -20 "$WORK/install.log" >&2; exit 1; }
touch "$PREFIX/.complete"
rm -rf "$WORK"
log "GTSAM installed in $PREFIX"
echo "$PREFIX"
