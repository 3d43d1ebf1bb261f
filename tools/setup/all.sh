#!/usr/bin/env bash
# make setup: everything a fresh Debian 12 machine needs, idempotent; slow parts cached in
# $HVIO_CACHE (default ~/.cache/hybrid_vio) outside the work tree.
source "$(dirname "${BASH_SOURCE[0]}")/common.sh"
cd "$REPO_ROOT"
t0=$SECONDS
bash tools/setup/apt.sh
bash tools/setup/venv.sh
GTSAM_PREFIX="$(bash tools/setup/gtsam.sh)"
ORT_HEADERS="$(bash tools/setup/onnxruntime_sdk.sh)"
PY="$REPO_ROOT/.venv/bin/python"
ORT_LIB="$("$PY" -c 'import onnxruntime, pathlib; print(sorted((pathlib.Path(onnxruntime.__file__).parent / "capi").glob("libonnxruntime.so*"))[0])')"
BUILD="$REPO_ROOT/build/runtime"
mkdir -p "$REPO_ROOT/build"
exec 9>"$REPO_ROOT/build/.runtime.lock"; flock 9  # one build of this tree at a time
log "C++ runtime: configure + build in build/runtime"
# ccache in the cache folder: a fresh clone (CI) or a second work tree recompiles only what changed.
export CCACHE_DIR="$HVIO_CACHE/ccache" CCACHE_BASEDIR="$REPO_ROOT" CCACHE_NOHASHDIR=1
LAUNCHER=(); command -v ccache >/dev/null && LAUNCHER=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache)
cmake -S runtime_cpp -B "$BUILD" -G Ninja -DCMAKE_BUILD_TYPE=Release \
  -DCMAKE_PREFIX_PATH="$GTSAM_PREFIX;$("$PY" -c 'import pybind11; print(pybind11.get_cmake_dir())')" \
  -DONNXRUNTIME_ROOT="$ORT_HEADERS" -DHVIO_DEFAULT_ORT_LIBRARY="$ORT_LIB" \
  -DPython_EXECUTABLE="$PY" "${LAUNCHER[@]}" >"$BUILD.configure.log" 2>&1 \
  || { cat "$BUILD.configure.log" >&2; exit 1; }
cmake --build "$BUILD" -j "$(nproc)" >&2
# hvio-run on the venv's PATH (skipped where .venv is a link shared by several work trees).
if [[ ! -L "$REPO_ROOT/.venv" ]]; then ln -sfn "$BUILD/hvio-run" "$REPO_ROOT/.venv/bin/hvio-run"; fi
# The Python package, editable (pure Python; the extension was just written into hybrid_vio/).
STAMP="$REPO_ROOT/.venv/.hvio-editable"
if [[ ! -f "$STAMP" ]] || ! "$PY" -c 'import hybrid_vio, sys; sys.exit(0 if hybrid_vio.__file__.startswith(sys.argv[1]) else 1)' "$REPO_ROOT" 2>/dev/null; then
  SSL_CERT_FILE="${SSL_CERT_FILE:-/etc/ssl/certs/ca-certificates.crt}" UV_NATIVE_TLS=1 \
    "$HVIO_CACHE/tools-venv/bin/uv" pip install --quiet --python "$PY" --no-deps -e "$REPO_ROOT" >&2
  touch "$STAMP"
fi
log "setup complete in $((SECONDS - t0)) s"
