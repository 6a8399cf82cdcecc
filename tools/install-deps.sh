#!/usr/bin/env bash
# Installs the Debian packages the project needs: only those missing, non-interactive, idempotent.
set -euo pipefail

packages=(
  cmake g++ make ninja-build pkg-config clang clang-format clang-tidy
  libeigen3-dev libpcap-dev libxxhash-dev libyaml-cpp-dev libpugixml-dev nlohmann-json3-dev libcli11-dev
  libembree-dev libtbb-dev libbullet-dev libassimp-dev
  libopencv-core-dev libopencv-imgproc-dev libopencv-imgcodecs-dev
  libopencv-features2d-dev libopencv-calib3d-dev libopencv-flann-dev
  libgtest-dev libgmock-dev libbenchmark-dev libclang-rt-14-dev
  tshark
  libboost-dev libzstd-dev slurm-wlm munge
  librosbag-dev libsensor-msgs-dev libnav-msgs-dev libgeometry-msgs-dev libtf2-msgs-dev
  python3-rosbag python3-sensor-msgs python3-nav-msgs python3-tf2-msgs
  python3-dev pybind11-dev python3-numpy python3-pytest
)

missing=()
for package in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$package" 2>/dev/null | grep -q "install ok installed" ||
    missing+=("$package")
done
[ ${#missing[@]} -eq 0 ] && exit 0

echo "install-deps: installing ${missing[*]}"
sudo_cmd=()
[ "$(id -u)" -eq 0 ] || sudo_cmd=(sudo)
export DEBIAN_FRONTEND=noninteractive
"${sudo_cmd[@]}" apt-get update -qq
"${sudo_cmd[@]}" apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
