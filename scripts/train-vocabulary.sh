#!/usr/bin/env bash
# Trains the committed vocabulary config/vocabulary/minemap-v1.mmvoc (`minemap slam
# --vocabulary`): ORB descriptors of short simulated roadways of every preset (rendered here,
# a few seeds each) and, when ../shared/data is there, the TUM RGB-D colour frames and the
# ChArUco photos. Usage: scripts/train-vocabulary.sh [BUILD_DIR] [OUT]
set -euo pipefail
build=${1:-build}
out=${2:-config/vocabulary/minemap-v1.mmvoc}
minemap="$build/bin/minemap"
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
folders=()
for preset in clear dusty dark weak-texture loop; do
  for seed in 101 102; do
    dir="$work/$preset-$seed"
    # 40 frames 0.75 m apart (2 Hz at 1.5 m/s): 30 m of roadway each.
    "$minemap" -q sim roadway --preset "$preset" --seed "$seed" --length 40 --rate 2 \
      --frames 40 --out "$dir"
    folders+=("$dir/rgb")
  done
done
data=../shared/data
for extra in "$data/tum_rgbd_freiburg1_rpy/rgb" "$data/opencv_charuco_tutorial_photos/images"; do
  if [ -d "$extra" ]; then folders+=("$extra"); fi
done
mkdir -p "$(dirname "$out")"
# Every 4th image of each folder: 10 of each simulated roadway, about 200 TUM frames.
"$minemap" vocab train --images "${folders[@]}" --every 4 --out "$out"
