#!/usr/bin/env bash
# Assembles the ONNX Runtime C/C++ SDK from registries and prints its prefix:
#   include/  headers of Debian trixie's libonnxruntime-dev (headers only; its library package
#             needs glibc 2.38, so it is never installed, only unpacked);
#   the library itself is NOT linked: the runtime dlopen()s libonnxruntime at run time
#   (ORT_API_MANUAL_INIT), by default the one inside the onnxruntime Python wheel, so that
#   the versioned symbols of one release never pin the binary and a Jetson can use its own build.
source "$(dirname "${BASH_SOURCE[0]}")/common.sh"
ORT_HEADERS_DEB_VERSION=1.21.0+dfsg-1
KEY="$(hash_of "$ORT_HEADERS_DEB_VERSION")"
PREFIX="$HVIO_CACHE/onnxruntime-headers-$KEY"
if [[ -f "$PREFIX/.complete" ]]; then echo "$PREFIX"; exit 0; fi
rm -rf "$PREFIX"; mkdir -p "$PREFIX"
APT_DIR="$HVIO_CACHE/build/apt-trixie"
mkdir -p "$APT_DIR/lists/partial" "$APT_DIR/archives/partial" "$APT_DIR/etc"
cat >"$APT_DIR/etc/trixie.sources" <<SRC
Types: deb
URIs: http://deb.debian.org/debian
Suites: trixie
Components: main
Signed-By: /usr/share/keyrings/debian-archive-keyring.gpg
SRC
# A private state dir and sources list: the system's apt state is left untouched.
APT_OPTS=(-o Dir::State::Lists="$APT_DIR/lists" -o Dir::Etc::SourceList=/dev/null
          -o Dir::Etc::SourceParts="$APT_DIR/etc" -o Dir::Cache::Archives="$APT_DIR/archives"
          -o Dir::Cache="$APT_DIR" -o APT::Get::List-Cleanup=0)
log "ONNX Runtime headers: fetching libonnxruntime-dev=$ORT_HEADERS_DEB_VERSION (Debian trixie)"
apt-get "${APT_OPTS[@]}" update -qq >&2
( cd "$APT_DIR" && apt-get "${APT_OPTS[@]}" download -qq "libonnxruntime-dev=$ORT_HEADERS_DEB_VERSION" >&2 )
dpkg -x "$APT_DIR"/libonnxruntime-dev_*.deb "$APT_DIR/unpacked"
HDR="$(dirname "$(find "$APT_DIR/unpacked" -name onnxruntime_cxx_api.h | head -n1)")"
[[ -f "$HDR/onnxruntime_c_api.h" ]] || { log "onnxruntime headers missing in the .deb"; exit 1; }
mkdir -p "$PREFIX/include"; cp "$HDR"/*.h "$PREFIX/include/"
rm -rf "$APT_DIR"
touch "$PREFIX/.complete"
echo "$PREFIX"
