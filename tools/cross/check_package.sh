#!/usr/bin/env bash
# Checks the aarch64 tarball as a vehicle would use it: unpacked into a fresh folder elsewhere,
# run under qemu-user with a guest root that holds only glibc (so every other library must come
# from the package), `hvio-run version`, `model-info` on each shipped model and `run` on the
# demo sequence with the shipped config. The loader's LD_DEBUG=files log must show every
# library loaded from the package or from glibc, none from this machine's build paths.
# Usage: check_package.sh TARBALL
source "$(dirname "${BASH_SOURCE[0]}")/../setup/common.sh"
cd "$REPO_ROOT"
source tools/cross/qemu.sh
TARBALL="$(realpath "${1:?usage: check_package.sh TARBALL}")"
WORK="$(mktemp -d /tmp/hvio-pkg-check.XXXXXX)"
trap 'rm -rf "$WORK"' EXIT
glibc_root "$WORK/vehicle-root"
tar -C "$WORK" -xzf "$TARBALL"
PKG="$(find "$WORK" -mindepth 1 -maxdepth 1 -type d -name 'hvio-runtime-*')"
file -b "$PKG/bin/hvio-run" | grep -q 'ARM aarch64' || { log "bin/hvio-run is not ARM aarch64"; exit 1; }
cd "$WORK"  # not the repository: nothing may resolve relative to it
vehicle() { LD_DEBUG=files LD_DEBUG_OUTPUT="$WORK/ld" "$QEMU" -L "$WORK/vehicle-root" "$PKG/bin/hvio-run" "$@"; }
vehicle version >"$WORK/version.json"
log "package check: hvio-run version: $(tr -d '\n ' <"$WORK/version.json" | cut -c1-160)"
while read -r model; do
  vehicle model-info --model "$model" >/dev/null
  log "package check: model-info ${model#"$PKG"/} ok"
done < <(find "$PKG/models" -name '*.onnx')
SEQ="$REPO_ROOT/build/cross-demo/sequence"
if [[ -d "$SEQ" ]]; then
  vehicle run --seq "$SEQ" --config "$PKG/configs/runtime/tank_survey.yaml" --out "$WORK/run" >/dev/null
  log "package check: run on the demo sequence: $(wc -l <"$WORK/run/trajectory.tum") poses"
fi
# Every object the loader opened, as a guest path.
mapfile -t loaded < <(sed -n 's/.*calling init: \(.*\)$/\1/p' "$WORK"/ld.* | sort -u)
((${#loaded[@]})) || { log "LD_DEBUG logged no library loads"; exit 1; }
bad=0
for lib in "${loaded[@]}"; do
  lib="$(realpath -ms "$lib")"  # $ORIGIN/../lib -> .../bin/../lib
  case "$lib" in
    "$PKG"/lib/*|/lib/aarch64-linux-gnu/*|/lib/ld-linux-aarch64.so.1) ;;
    *) log "loaded from outside the package and glibc: $lib"; bad=1 ;;
  esac
done
((bad == 0)) || exit 1
log "package check: ${#loaded[@]} libraries loaded, all from the package or glibc; ok"
