#!/usr/bin/env bash
# Debian packages of the C++ runtime. Idempotent: apt runs only if something is missing.
source "$(dirname "${BASH_SOURCE[0]}")/common.sh"
PACKAGES=(build-essential cmake ninja-build pkg-config libgtest-dev
  libeigen3-dev libopencv-dev libyaml-cpp-dev nlohmann-json3-dev
  libboost-serialization-dev libboost-system-dev libboost-filesystem-dev libboost-thread-dev
  libboost-program-options-dev libboost-date-time-dev libboost-timer-dev libboost-chrono-dev
  libboost-regex-dev libdeflate-dev ccache clang-format
  chromium)  # chromium: the headless-browser check of the survey report (tests/test_survey.py)
missing=()
for p in "${PACKAGES[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ((${#missing[@]})); then
  SUDO=""; [[ $(id -u) -eq 0 ]] || SUDO="sudo"
  log "apt: installing ${missing[*]}"
  $SUDO apt-get update -q >&2
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -q --no-install-recommends "${missing[@]}" >&2
fi
