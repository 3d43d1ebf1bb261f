# Runs aarch64 programs of build/aarch64 under qemu-user. Sourced, not run (needs common.sh).
# qemu_sysroot ARGS...   with the whole arm64 sysroot as the guest's root (build-tree binaries)
# glibc_root DIR [FROM]  makes DIR a root holding only glibc (the part of a vehicle's OS that
#                        the package does not bring), from the sysroot's libc6 or folder FROM
BUILD="$REPO_ROOT/build/aarch64"
[[ -f "$BUILD/cross.env" ]] || { log "no aarch64 build: run make cross-aarch64 first"; exit 1; }
# shellcheck disable=SC1091
source "$BUILD/cross.env"
QEMU="$(command -v qemu-aarch64-static || command -v qemu-aarch64)"
qemu_sysroot() { "$QEMU" -L "$SYSROOT" "$@"; }
# qemu-user 7.2 (Debian 12) shows the guest the host's x86 /proc/cpuinfo, which ONNX Runtime's
# cpuinfo cannot parse as an arm64 one (it dereferences a null core and segfaults). qemu looks
# a guest path up under -L first, so DIR/proc/cpuinfo stands in: two generic ARMv8-A cores
# (Cortex-A57, as a Jetson Nano/TX2), NEON only, the features every aarch64 CPU has.
fake_cpuinfo() {
  local dir="$1" i
  mkdir -p "$dir/proc"
  for i in 0 1; do
    printf 'processor\t: %d\nBogoMIPS\t: 62.50\nFeatures\t: fp asimd evtstrm cpuid\nCPU implementer\t: 0x41\n' "$i"
    printf 'CPU architecture: 8\nCPU variant\t: 0x1\nCPU part\t: 0xd07\nCPU revision\t: 1\n\n'
  done >"$dir/proc/cpuinfo"
}
fake_cpuinfo "$SYSROOT"  # the guest root of ctest (the toolchain's emulator) and qemu_sysroot
glibc_root() {
  local dir="$1" from="${2:-$SYSROOT/lib/aarch64-linux-gnu}" f
  mkdir -p "$dir/lib/aarch64-linux-gnu"
  for f in ld-linux-aarch64.so.1 libc.so.6 libm.so.6 libpthread.so.0 libdl.so.2 librt.so.1 libresolv.so.2; do
    cp -L "$from/$f" "$dir/lib/aarch64-linux-gnu/"
  done
  ln -sfn aarch64-linux-gnu/ld-linux-aarch64.so.1 "$dir/lib/ld-linux-aarch64.so.1"
  mkdir -p "$dir/etc"; : >"$dir/etc/ld.so.cache"  # not the host's cache
  fake_cpuinfo "$dir"
}
