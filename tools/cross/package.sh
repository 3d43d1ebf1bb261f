#!/usr/bin/env bash
# make package-aarch64: a relocatable tarball of the aarch64 runtime for the vehicle (Jetson):
#   bin/hvio-run            RPATH $ORIGIN/../lib only (checked), stripped
#   lib/                    every shared library hvio-run needs (DT_NEEDED closure, found in the
#                           cross GTSAM, the arm64 sysroot, the ONNX Runtime aarch64 wheel),
#                           except glibc's own, which the vehicle's OS provides (GLIBC_MIN)
#   lib/glibc/, bin/hvio-run.sh  the build's glibc and a launcher that starts hvio-run with it,
#                           for a vehicle whose glibc is older than GLIBC_MIN (JetPack 5 and 6)
#   models/, configs/       the shipped ONNX models, the loop vocabulary and the runtime configs
#   README.md, MANIFEST.txt docs/deploy_jetson.md; every file with size and sha256
# Prints the tarball's path on stdout, its size and contents on stderr.
source "$(dirname "${BASH_SOURCE[0]}")/../setup/common.sh"
cd "$REPO_ROOT"
BUILD="$REPO_ROOT/build/aarch64"
[[ -f "$BUILD/cross.env" ]] || { log "no aarch64 build: run make cross-aarch64 first"; exit 1; }
# shellcheck disable=SC1091
source "$BUILD/cross.env"
VERSION="$(sed -n 's/^project(hvio_runtime VERSION \([0-9.]*\).*/\1/p' runtime_cpp/CMakeLists.txt)"
NAME="hvio-runtime-$VERSION-$(git rev-parse --short=8 HEAD)-aarch64"
OUT="$REPO_ROOT/build/package-aarch64"
STAGE="$OUT/$NAME"
rm -rf "$OUT"; mkdir -p "$STAGE/lib"
cmake --install "$BUILD" --prefix "$STAGE" --strip >/dev/null
cp "$ORT_AARCH64/$ORT_LIB" "$STAGE/lib/"
# glibc's libraries come from the vehicle's OS (they must match its loader).
GLIBC_RE='^(ld-linux-aarch64\.so\.1|libc\.so\.6|libm\.so\.6|libpthread\.so\.0|libdl\.so\.2|librt\.so\.1|libresolv\.so\.2|libutil\.so\.1|libanl\.so\.1)$'
SEARCH=("$GTSAM_PREFIX/lib" "$SYSROOT/usr/lib/aarch64-linux-gnu" "$SYSROOT/lib/aarch64-linux-gnu")
needed() { aarch64-linux-gnu-readelf -d "$1" | sed -n 's/.*(NEEDED).*\[\(.*\)\]/\1/p'; }
# glibc in lib/glibc, outside the RPATH: started by the system's loader, hvio-run keeps the
# system's glibc (a loader and a libc of different releases cannot be mixed); bin/hvio-run.sh
# starts it with the packaged loader, which takes lib/glibc first.
bundle_glibc() {
  local stage="$1" f
  mkdir -p "$stage/lib/glibc"
  for f in ld-linux-aarch64.so.1 libc.so.6 libm.so.6 libpthread.so.0 libdl.so.2 librt.so.1 libresolv.so.2; do
    cp -L "$SYSROOT/lib/aarch64-linux-gnu/$f" "$stage/lib/glibc/$f"
  done
  cat >"$stage/bin/hvio-run.sh" <<'LAUNCHER'
#!/bin/sh
# hvio-run with the package's own glibc (lib/glibc), for any aarch64 Linux whose glibc is older
# than the one bin/hvio-run needs (MANIFEST.txt). HVIO_EXEC_WRAPPER, if set, is put in front
# of the command (e.g. "qemu-aarch64-static" to try the package on an x86_64 machine).
pkg="$(cd "$(dirname "$0")/.." && pwd -P)"
# shellcheck disable=SC2086  # the wrapper is a command with its arguments
exec ${HVIO_EXEC_WRAPPER:-} "$pkg/lib/glibc/ld-linux-aarch64.so.1" \
  --library-path "$pkg/lib/glibc:$pkg/lib" --argv0 "$0" "$pkg/bin/hvio-run" "$@"
LAUNCHER
  chmod +x "$stage/bin/hvio-run.sh"
}
queue=("$STAGE/bin/hvio-run" "$STAGE/lib/$ORT_LIB")
while ((${#queue[@]})); do
  f="${queue[0]}"; queue=("${queue[@]:1}")
  for lib in $(needed "$f"); do
    [[ "$lib" =~ $GLIBC_RE || -e "$STAGE/lib/$lib" ]] && continue
    src=""; for d in "${SEARCH[@]}"; do [[ -e "$d/$lib" ]] && { src="$d/$lib"; break; }; done
    [[ -n "$src" ]] || { log "$lib (needed by $(basename "$f")) is in none of: ${SEARCH[*]}"; exit 1; }
    cp -L "$src" "$STAGE/lib/$lib"; chmod u+w "$STAGE/lib/$lib"
    queue+=("$STAGE/lib/$lib")
  done
done
# Relocatable: no file may look for libraries through an absolute path of this machine.
rpath="$(aarch64-linux-gnu-readelf -d "$STAGE/bin/hvio-run" | sed -n 's/.*(RPATH).*\[\(.*\)\]/\1/p')"
[[ "$rpath" == '$ORIGIN/../lib' ]] || { log "bin/hvio-run RPATH is '$rpath', not \$ORIGIN/../lib"; exit 1; }
for f in "$STAGE"/lib/*; do
  if aarch64-linux-gnu-readelf -d "$f" | grep -E '\((RPATH|RUNPATH)\)' | grep -v '\$ORIGIN' | grep -q .; then
    log "$(basename "$f") carries an absolute RPATH/RUNPATH"; exit 1
  fi
done
bundle_glibc "$STAGE"
mkdir -p "$STAGE/models" "$STAGE/configs"
find models -name '*.onnx' -o -name 'MODEL_CARD.md' -o -name '*.bow' -o -name '*.bow.json' | while read -r m; do
  mkdir -p "$STAGE/$(dirname "$m")"; cp "$m" "$STAGE/$m"
done
cp -r configs/runtime "$STAGE/configs/"
cp docs/deploy_jetson.md "$STAGE/README.md"
GLIBC_MIN="$(for f in "$STAGE"/bin/hvio-run "$STAGE"/lib/*.so*; do aarch64-linux-gnu-objdump -T "$f"; done \
  | grep -o 'GLIBC_[0-9.]*' | sort -uV | tail -n1)"
{
  echo "# $NAME: built $(date -u +%Y-%m-%dT%H:%MZ) by tools/cross/package.sh"
  echo "# needs on the vehicle: aarch64 Linux; bin/hvio-run with the vehicle's glibc >= ${GLIBC_MIN#GLIBC_} (the newest symbol version used), bin/hvio-run.sh with any (it brings lib/glibc)"
  echo "# size_bytes sha256 path"
  (cd "$STAGE" && find . -type f ! -name MANIFEST.txt | sort | while read -r f; do
    printf '%s %s %s\n' "$(stat -c %s "$f")" "$(sha256sum "$f" | cut -c1-16)" "${f#./}"; done)
} >"$STAGE/MANIFEST.txt"
TARBALL="$OUT/$NAME.tar.gz"
tar -C "$OUT" -czf "$TARBALL" "$NAME"
log "package: $TARBALL ($(du -h "$TARBALL" | cut -f1) compressed, $(du -sh "$STAGE" | cut -f1) unpacked, $(find "$STAGE" -type f | wc -l) files)"
log "needs glibc >= ${GLIBC_MIN#GLIBC_} on the vehicle; contents:"
(cd "$OUT" && tar -tvzf "$TARBALL" | awk '{printf "  %10s  %s\n", $3, $6}') >&2
echo "$TARBALL"
