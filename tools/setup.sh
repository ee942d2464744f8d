#!/usr/bin/env bash
# Installs every Debian 12 package yubi needs to build, test and run.
# Idempotent and non-interactive: packages already present are not touched,
# and the package lists are refreshed only when something has to be installed.
set -euo pipefail

PACKAGES=(
  build-essential cmake ninja-build pkg-config git
  libopencv-dev
  libeigen3-dev
  libceres-dev
  libyaml-cpp-dev
  nlohmann-json3-dev
  libcli11-dev
  libspdlog-dev
  libzmq3-dev cppzmq-dev
  libmsgpack-dev
  libaravis-dev aravis-tools libusb-1.0-0-dev libglib2.0-dev
  libv4l-dev
  libavcodec-dev libavformat-dev libavutil-dev libswscale-dev ffmpeg
  libzstd-dev zstd
  libgtest-dev libgmock-dev
  libbenchmark-dev
  clang libclang-rt-14-dev clang-format
  python3-zmq
  libwebsockets-dev libjs-three
  chromium python3-websocket
  iproute2 util-linux nftables
)

missing=()
for p in "${PACKAGES[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

if ((${#missing[@]} == 0)); then
  echo "setup: all ${#PACKAGES[@]} packages present"
  exit 0
fi

SUDO=""
if [[ $(id -u) -ne 0 ]]; then SUDO="sudo"; fi
echo "setup: installing ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -q
$SUDO apt-get install -y -q --no-install-recommends "${missing[@]}"
echo "setup: done"
