#!/usr/bin/env bash
# Assembles an arm64 sysroot from Debian 12's own arm64 packages, unpacked with dpkg-deb -x
# into $HVIO_CACHE (never installed: the host's amd64 packages are left alone), and prints
# its path. apt runs with a private state dir, so the host needs no `dpkg --add-architecture`.
#   RUNTIME_SEEDS: libraries the runtime and GTSAM link, with their full Depends closure;
#   DEV_ONLY:      headers, .so links and CMake configs, taken without their Depends (they
#                  name every OpenCV module, and OpenCV's CMake config checks that each
#                  module's file exists, so all module libraries come too, unlinked).
source "$(dirname "${BASH_SOURCE[0]}")/../setup/common.sh"
source "$(dirname "${BASH_SOURCE[0]}")/private_apt.sh"
SUITE=bookworm
RUNTIME_SEEDS=(libc6-dev libstdc++-12-dev libyaml-cpp0.7 libdeflate0
  libopencv-core406 libopencv-imgproc406 libopencv-imgcodecs406 libopencv-video406
  libopencv-features2d406 libopencv-calib3d406)
BOOST_PARTS=(serialization system filesystem thread timer chrono date-time program-options regex atomic)
for p in "${BOOST_PARTS[@]}"; do RUNTIME_SEEDS+=("libboost-${p}1.74.0"); done
DEV_ONLY=(libeigen3-dev nlohmann-json3-dev libyaml-cpp-dev libgtest-dev libboost1.74-dev libdeflate-dev)
for p in "${BOOST_PARTS[@]}"; do DEV_ONLY+=("libboost-${p}1.74-dev"); done
# Packages in the closure that no linked library needs (data, fonts, maintainer tools, the
# Mesa/LLVM graphics drivers pulled in through alternatives): skipped to keep the sysroot small.
SKIP_RE='^(fonts-|xfonts-|ttf-|.*-data$|.*-common$|dpkg$|debconf$|cdebconf$|tar$|install-info$|lsb-base$|sysvinit-utils$|libllvm|libgl1-mesa-dri$|libz3-)'
KEY="$(hash_of "$SUITE ${RUNTIME_SEEDS[*]} ${DEV_ONLY[*]} $SKIP_RE")"
SYSROOT="$HVIO_CACHE/sysroot-aarch64-$KEY"
# Maintainer scripts never run in an unpacked sysroot, so the links they would make through
# update-alternatives are missing: BLAS and LAPACK (needed via libopencv_imgcodecs -> libgdal ->
# libarmadillo) point at Debian's reference libblas3 / liblapack3, as a fresh install would.
# A few libraries (libarmadillo, libogdi) sit in /usr/lib, outside the multiarch folder the
# toolchain hands the linker (-rpath-link): linked into it. Idempotent; also applied to a
# sysroot made before this step existed.
alternatives() {
  local lib="$1/usr/lib/aarch64-linux-gnu" f
  [[ -e "$lib/libblas.so.3" ]] || ln -sfn blas/libblas.so.3 "$lib/libblas.so.3"
  [[ -e "$lib/liblapack.so.3" ]] || ln -sfn lapack/liblapack.so.3 "$lib/liblapack.so.3"
  for f in "$1"/usr/lib/lib*.so.*; do
    [[ -e "$lib/$(basename "$f")" ]] || ln -sfn "../$(basename "$f")" "$lib/$(basename "$f")"
  done
}
if [[ -f "$SYSROOT/.complete" ]]; then alternatives "$SYSROOT"; echo "$SYSROOT"; exit 0; fi
APT_DIR="$HVIO_CACHE/build/apt-arm64"
rm -rf "$SYSROOT" "$APT_DIR"
mkdir -p "$SYSROOT"
private_apt "$APT_DIR" "$SUITE $SUITE-updates" "$SUITE-security"
log "arm64 sysroot: package lists ($SUITE, arm64)"
apt-get "${APT_OPTS[@]}" update -qq >&2
DEPENDS_OPTS=(--recurse --no-recommends --no-suggests --no-conflicts --no-breaks --no-replaces --no-enhances)
# Top-level lines of `apt-cache depends --recurse` are package names; virtual ones are <...>.
mapfile -t CLOSURE < <(apt-cache "${APT_OPTS[@]}" depends "${DEPENDS_OPTS[@]}" "${RUNTIME_SEEDS[@]}" 2>/dev/null \
  | grep -v '^[ <]' | grep -Ev "$SKIP_RE" | sort -u)
# Every OpenCV module's -dev and library package (named by libopencv-dev's direct Depends).
mapfile -t OPENCV < <(apt-cache "${APT_OPTS[@]}" depends libopencv-dev libopencv-contrib-dev 2>/dev/null \
  | sed -n 's/^  Depends: \(libopencv[a-z0-9-]*\)$/\1/p' | sort -u)
mapfile -t OPENCV_LIBS < <(apt-cache "${APT_OPTS[@]}" depends "${OPENCV[@]}" 2>/dev/null \
  | sed -n 's/^  Depends: \(libopencv-[a-z0-9-]*406\)$/\1/p' | sort -u)
ALL=("${CLOSURE[@]}" "${DEV_ONLY[@]}" libopencv-dev "${OPENCV[@]}" "${OPENCV_LIBS[@]}")
mapfile -t ALL < <(printf '%s\n' "${ALL[@]}" | sort -u)
log "arm64 sysroot: downloading ${#ALL[@]} packages"
( cd "$APT_DIR/debs" && apt-get "${APT_OPTS[@]}" download -qq "${ALL[@]}" >&2 )
for deb in "$APT_DIR"/debs/*.deb; do dpkg-deb -x "$deb" "$SYSROOT"; done
# Absolute symlinks (e.g. lib/aarch64-linux-gnu/libfoo.so -> /lib/...) must point inside.
find "$SYSROOT" -type l -lname '/*' -print0 | while IFS= read -r -d '' link; do
  ln -sfn "$SYSROOT$(readlink "$link")" "$link"
done
alternatives "$SYSROOT"
printf '%s\n' "${ALL[@]}" >"$SYSROOT/.packages"
rm -rf "$APT_DIR"
touch "$SYSROOT/.complete"
log "arm64 sysroot ready in $SYSROOT ($(du -sh "$SYSROOT" | cut -f1))"
echo "$SYSROOT"
