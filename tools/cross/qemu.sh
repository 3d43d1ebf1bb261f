# Runs aarch64 programs of build/aarch64 under qemu-user. Sourced, not run (needs common.sh).
# qemu_sysroot ARGS...   with the whole arm64 sysroot as the guest's root (build-tree binaries)
# glibc_root DIR         makes DIR a root holding only glibc (the part of a vehicle's OS that
#                        the package does not bring), from the sysroot's libc6
BUILD="$REPO_ROOT/build/aarch64"
[[ -f "$BUILD/cross.env" ]] || { log "no aarch64 build: run make cross-aarch64 first"; exit 1; }
# shellcheck disable=SC1091
source "$BUILD/cross.env"
QEMU="$(command -v qemu-aarch64-static || command -v qemu-aarch64)"
qemu_sysroot() { "$QEMU" -L "$SYSROOT" "$@"; }
glibc_root() {
  local dir="$1" f
  mkdir -p "$dir/lib/aarch64-linux-gnu"
  for f in ld-linux-aarch64.so.1 libc.so.6 libm.so.6 libpthread.so.0 libdl.so.2 librt.so.1 libresolv.so.2; do
    cp -L "$SYSROOT/lib/aarch64-linux-gnu/$f" "$dir/lib/aarch64-linux-gnu/"
  done
  ln -sfn aarch64-linux-gnu/ld-linux-aarch64.so.1 "$dir/lib/ld-linux-aarch64.so.1"
  mkdir -p "$dir/etc"; : >"$dir/etc/ld.so.cache"  # not the host's cache
}
