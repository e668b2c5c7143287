#!/usr/bin/env bash
# Installs every build/run dependency of lapfov from Debian 12 packages.
# Idempotent: packages already present are skipped by apt. Nothing is downloaded
# outside Debian's archive, at install, build or run time.
set -euo pipefail

PKGS=(
  build-essential cmake ninja-build ccache pkg-config git
  libeigen3-dev
  libopencv-dev libopencv-contrib-dev
  gstreamer1.0-plugins-base  # appsink, videotestsrc: GStreamer cameras (data::open_camera), its test
  libhdf5-dev
  libyaml-cpp-dev
  libcli11-dev
  nlohmann-json3-dev
  libgtest-dev libgmock-dev
  libbenchmark-dev
  libtorch-dev
  libgloo-dev  # c10d ProcessGroupGloo: data-parallel training (perception/distributed)
  clang-14 libfuzzer-14-dev  # scripts/fuzz.sh: libFuzzer (-fsanitize=fuzzer) with ASan/UBSan
  libopenblas0-pthread
  python3 python3-torch python3-numpy
  # ROS 1 (lapfov_ros, import_rosbag, tests/ros; docs/ros.md): ~232 MB, ~1 min to install
  libroscpp-dev librosbag-dev libtf2-ros-dev libsensor-msgs-dev libgeometry-msgs-dev
  libdiagnostic-msgs-dev libcv-bridge-dev ros-core
  python3-rosbag python3-sensor-msgs python3-geometry-msgs python3-tf2-msgs  # tests/ros/write_bag.py
)

missing=()
for p in "${PKGS[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done

if [ ${#missing[@]} -eq 0 ]; then
  echo "[install_deps] all ${#PKGS[@]} packages present"
  exit 0
fi

echo "[install_deps] installing: ${missing[*]}"
SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update
$SUDO apt-get install -y --no-install-recommends "${missing[@]}"
