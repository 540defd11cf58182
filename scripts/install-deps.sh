#!/usr/bin/env bash
# Installs the Debian 12 packages minemap builds against. Idempotent: does
# nothing when every package is present; runs `apt-get update` only when one
# is missing; uses sudo when not root.
#   scripts/install-deps.sh --ros   (or MINEMAP_ROS=1) also installs ROS 1 (Debian's own
#   packages: rosbag_storage, roscpp, message_filters, tf2_ros, the messages, roscore), for
#   --bag, minemap_ros and the ros tests; about 230 MB (README, "ROS 1").
set -euo pipefail

with_ros="${MINEMAP_ROS:-0}"
for arg in "$@"; do
  case "$arg" in
    --ros) with_ros=1 ;;
    *) echo "install-deps: unknown argument '$arg' (only --ros)" >&2; exit 2 ;;
  esac
done

packages=(
  build-essential cmake pkg-config git
  libeigen3-dev
  libopencv-dev libopencv-contrib-dev
  libceres-dev
  liboctomap-dev
  libtbb-dev
  libcli11-dev
  nlohmann-json3-dev
  libspdlog-dev
  libgtest-dev libgmock-dev
  libbenchmark-dev
  libnanoflann-dev
  libdynamicedt3d-dev
  libpng-dev zlib1g-dev
  libdeflate-dev                # io/: the fast PNG decoder's inflate
  chromium libjs-three          # report.html: its browser test and the bundled three.js
  clang-14 libclang-rt-14-dev  # make fuzz: clang++-14 and the libFuzzer runtime
)

if [ "$with_ros" = 1 ]; then
  packages+=(
    ros-core                     # roscore, roslaunch, rosbag, rostopic
    librosbag-storage-dev libroscpp-dev libmessage-filters-dev libtf2-ros-dev
    libstd-msgs-dev libstd-srvs-dev libsensor-msgs-dev libgeometry-msgs-dev libnav-msgs-dev
  )
fi

missing=()
for p in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

if [ ${#missing[@]} -eq 0 ]; then
  echo "install-deps: all ${#packages[@]} packages present"
  exit 0
fi

sudo_cmd=()
if [ "$(id -u)" -ne 0 ]; then
  sudo_cmd=(sudo)
fi

echo "install-deps: installing ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
"${sudo_cmd[@]}" apt-get update -q
"${sudo_cmd[@]}" apt-get install -y -q --no-install-recommends "${missing[@]}"
