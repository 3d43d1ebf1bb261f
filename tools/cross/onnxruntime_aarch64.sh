#!/usr/bin/env bash
# ONNX Runtime for aarch64: the CPU library inside PyPI's onnxruntime manylinux aarch64 wheel,
# the same release as the x86 one in requirements/lock.txt. The runtime dlopen()s it (as on
# x86, see onnxruntime_sdk.sh), so it is fetched and unpacked, never linked. Prints the folder.
source "$(dirname "${BASH_SOURCE[0]}")/../setup/common.sh"
ORT_VERSION="$(sed -n 's/^onnxruntime==\([0-9.]*\).*/\1/p' "$REPO_ROOT/requirements/lock.txt")"
[[ -n "$ORT_VERSION" ]] || { log "requirements/lock.txt pins no onnxruntime==X"; exit 1; }
PLATFORM=manylinux_2_28_aarch64
PYTHON_VERSION=3.11  # any CPython the release has a wheel for: only the C library is used
KEY="$(hash_of "$ORT_VERSION $PLATFORM $PYTHON_VERSION")"
PREFIX="$HVIO_CACHE/onnxruntime-aarch64-$ORT_VERSION-$KEY"
if [[ -f "$PREFIX/.complete" ]]; then echo "$PREFIX"; exit 0; fi
WORK="$HVIO_CACHE/build/ort-aarch64-$KEY"
rm -rf "$WORK" "$PREFIX"; mkdir -p "$WORK" "$PREFIX"
log "ONNX Runtime $ORT_VERSION (aarch64): fetching the $PLATFORM wheel from PyPI"
python3 -m pip download --quiet --no-deps --only-binary :all: --platform "$PLATFORM" \
  --python-version "$PYTHON_VERSION" "onnxruntime==$ORT_VERSION" -d "$WORK" >&2
python3 -m zipfile -e "$WORK"/onnxruntime-*.whl "$WORK/unpacked"
LIB="$WORK/unpacked/onnxruntime/capi/libonnxruntime.so.$ORT_VERSION"
[[ -f "$LIB" ]] || { log "no libonnxruntime.so.$ORT_VERSION in the aarch64 wheel"; exit 1; }
file -b "$LIB" | grep -q 'ARM aarch64' || { log "$LIB is not an aarch64 library"; exit 1; }
cp "$LIB" "$PREFIX/"
rm -rf "$WORK"
touch "$PREFIX/.complete"
echo "$PREFIX"
