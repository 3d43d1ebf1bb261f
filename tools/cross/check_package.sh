#!/usr/bin/env bash
# Checks the aarch64 tarball as a vehicle would use it: unpacked into a fresh folder elsewhere,
# run under qemu-user with a guest root that holds only glibc (so every other library must come
# from the package): `hvio-run version`, `model-info` on each shipped model and `run` on the
# demo sequence with the shipped config. Twice:
#   current vehicle  the build's glibc (Debian 12, 2.36) as the OS's; bin/hvio-run directly
#   older vehicle    Debian 11's glibc 2.31 (JetPack 5's release) as the OS's: bin/hvio-run is
#                    refused by its loader, bin/hvio-run.sh runs it with the packaged glibc
# The loader's LD_DEBUG=files log must show every library loaded from the package or from the
# allowed glibc, none from this machine's build paths.
# Usage: check_package.sh TARBALL
source "$(dirname "${BASH_SOURCE[0]}")/../setup/common.sh"
cd "$REPO_ROOT"
source tools/cross/qemu.sh
TARBALL="$(realpath "${1:?usage: check_package.sh TARBALL}")"
OLD_GLIBC="$(bash tools/cross/old_glibc.sh)"
WORK="$(mktemp -d /tmp/hvio-pkg-check.XXXXXX)"
trap 'rm -rf "$WORK"' EXIT
glibc_root "$WORK/vehicle-root"
glibc_root "$WORK/old-vehicle-root" "$OLD_GLIBC/lib/aarch64-linux-gnu"
tar -C "$WORK" -xzf "$TARBALL"
PKG="$(find "$WORK" -mindepth 1 -maxdepth 1 -type d -name 'hvio-runtime-*')"
file -b "$PKG/bin/hvio-run" | grep -q 'ARM aarch64' || { log "bin/hvio-run is not ARM aarch64"; exit 1; }
cd "$WORK"  # not the repository: nothing may resolve relative to it
SEQ="$REPO_ROOT/build/cross-demo/sequence"

# guest_debug NAME: qemu options that make the guest's loader log its loads to ld.NAME.* (set
# for the guest only: the launcher's host shell must not log its own x86_64 libraries there)
guest_debug() { echo "-E LD_DEBUG=files -E LD_DEBUG_OUTPUT=$WORK/ld.$1"; }

# exercise NAME CMD...: runs the package's commands through CMD
exercise() {
  local name="$1"; shift
  local run=("$@") model
  "${run[@]}" version >"$WORK/version-$name.json"
  log "package check ($name): hvio-run version: $(tr -d '\n ' <"$WORK/version-$name.json" | cut -c1-120)"
  while read -r model; do
    "${run[@]}" model-info --model "$model" >/dev/null
    log "package check ($name): model-info ${model#"$PKG"/} ok"
  done < <(find "$PKG/models" -name '*.onnx')
  if [[ -d "$SEQ" ]]; then
    "${run[@]}" run --seq "$SEQ" --config "$PKG/configs/runtime/tank_survey.yaml" --out "$WORK/run-$name" >/dev/null
    log "package check ($name): run on the demo sequence: $(wc -l <"$WORK/run-$name/trajectory.tum") poses"
  fi
}

# loaded_from NAME GLIBC_DIR...: every object the loader opened lies in the package's lib/ or
# one of the GLIBC_DIRs (guest paths).
loaded_from() {
  local name="$1" lib ok dir bad=0; shift
  mapfile -t loaded < <(sed -n 's/.*calling init: \(.*\)$/\1/p' "$WORK"/ld."$name".* | sort -u)
  ((${#loaded[@]})) || { log "LD_DEBUG logged no library loads ($name)"; exit 1; }
  for lib in "${loaded[@]}"; do
    lib="$(realpath -ms "$lib")"  # $ORIGIN/../lib -> .../bin/../lib
    ok=0
    [[ "$lib" == "$PKG"/lib/* && "$lib" != "$PKG"/lib/glibc/* ]] && ok=1
    for dir in "$@"; do [[ "$lib" == "$dir"/* ]] && ok=1; done
    ((ok)) || { log "($name) loaded from outside the package and the allowed glibc: $lib"; bad=1; }
  done
  ((bad == 0)) || exit 1
  log "package check ($name): ${#loaded[@]} libraries loaded, all from the package or $*; ok"
}

# shellcheck disable=SC2046  # guest_debug's words are options
exercise current "$QEMU" -L "$WORK/vehicle-root" $(guest_debug current) "$PKG/bin/hvio-run"
loaded_from current /lib/aarch64-linux-gnu /lib
if "$QEMU" -L "$WORK/old-vehicle-root" "$PKG/bin/hvio-run" version >/dev/null 2>"$WORK/old-direct.err"; then
  log "package check (older glibc): bin/hvio-run ran directly on glibc 2.31"
else
  log "package check (older glibc): bin/hvio-run directly is refused, as expected: $(grep -om1 "GLIBC_[0-9.]*' not found" "$WORK/old-direct.err" || head -c 120 "$WORK/old-direct.err")"
fi
exercise older env HVIO_EXEC_WRAPPER="$QEMU -L $WORK/old-vehicle-root $(guest_debug older)" "$PKG/bin/hvio-run.sh"
loaded_from older "$PKG/lib/glibc"
