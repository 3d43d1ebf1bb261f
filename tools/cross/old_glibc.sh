#!/usr/bin/env bash
# An older arm64 glibc for the package check: Debian 11's libc6 (glibc 2.31, the release of
# JetPack 5's Ubuntu 20.04), unpacked into $HVIO_CACHE and never installed. It stands in for a
# Jetson whose glibc is older than the one the package is built against (Debian 12's 2.36).
# apt runs with a private state (tools/cross/private_apt.sh), signature-checked.
# Prints the folder (its lib/aarch64-linux-gnu holds the loader and libc).
source "$(dirname "${BASH_SOURCE[0]}")/../setup/common.sh"
source "$(dirname "${BASH_SOURCE[0]}")/private_apt.sh"
SUITE=bullseye
PACKAGE=libc6
ROOT="$HVIO_CACHE/glibc-$SUITE-arm64-$(hash_of "$SUITE $PACKAGE")"
if [[ -f "$ROOT/.complete" ]]; then echo "$ROOT"; exit 0; fi
APT_DIR="$HVIO_CACHE/build/apt-arm64-$SUITE"
rm -rf "$ROOT" "$APT_DIR"
mkdir -p "$ROOT"
private_apt "$APT_DIR" "$SUITE"
log "older glibc: $PACKAGE from Debian $SUITE (arm64)"
apt-get "${APT_OPTS[@]}" update -qq >&2
( cd "$APT_DIR/debs" && apt-get "${APT_OPTS[@]}" download -qq "$PACKAGE" >&2 )
dpkg-deb -x "$APT_DIR"/debs/"$PACKAGE"_*.deb "$ROOT"
[[ -e "$ROOT/lib/aarch64-linux-gnu/libc.so.6" ]] || { log "no libc.so.6 in Debian $SUITE's $PACKAGE"; exit 1; }
rm -rf "$APT_DIR"
touch "$ROOT/.complete"
echo "$ROOT"
