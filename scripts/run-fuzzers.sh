#!/usr/bin/env bash
# Runs every libFuzzer harness of a fuzz build for FUZZ_SECONDS each (default 20), seeded with
# files the library's own writers make plus small samples of ../shared/data. Fails on the
# first harness that finds a crash, leak, timeout or sanitizer report; the input is kept in
# FUZZ_OUT (default <build>/fuzz-out) as crash-* / timeout-* / oom-*.
#   scripts/run-fuzzers.sh [build-fuzz] [harness ...]
set -euo pipefail
cd "$(dirname "$0")/.."
build=${1:-build-fuzz}
shift || true
seconds=${FUZZ_SECONDS:-20}
out=${FUZZ_OUT:-$build/fuzz-out}
shared=../shared/data
harnesses=("$@")
if [ ${#harnesses[@]} -eq 0 ]; then
  harnesses=(ply pcd tum_list tum_trajectory rig_config vehicle_config map_file octomap
             occupancy_grid esdf_file slam_map png)
fi

# Inputs larger than these bytes are not tried (-max_len): a few hundred points, voxels or
# lines already reach every branch of a parser.
max_len() {
  case "$1" in
    map_file | octomap | esdf_file | slam_map) echo 65536 ;;
    *) echo 16384 ;;
  esac
}

# Seeds: the writers' files, then the first lines of real files where a harness reads text.
seed() {
  local corpus=$out/seeds
  rm -rf "$corpus" && mkdir -p "$corpus"
  "$build/bin/fuzz_make_seeds" "$corpus"
  if [ -d "$shared" ]; then
    local tum=$shared/tum_rgbd_freiburg1_xyz
    [ -f "$tum/rgb.txt" ] && { head -n 40 "$tum/rgb.txt"; printf '\f'; head -n 40 "$tum/depth.txt"; } \
      >"$corpus/tum_list/fr1_xyz" || true
    [ -f "$tum/groundtruth.txt" ] && head -n 60 "$tum/groundtruth.txt" >"$corpus/tum_trajectory/fr1_xyz_gt"
    local estimate=$tum/estimates/orb_slam2_rgbd/CameraTrajectory.txt
    [ -f "$estimate" ] && head -n 60 "$estimate" >"$corpus/tum_trajectory/orb_slam2"
    local pcd
    pcd=$(find "$shared/jinchuan_mine_lidar_pcd" -name '*.pcd' 2>/dev/null | head -n 1 || true)
    # A real PCD's header alone: the body is past -max_len.
    [ -n "$pcd" ] && head -c 2048 "$pcd" >"$corpus/pcd/jinchuan_head" || true
  fi
}

seed
mkdir -p "$out/artifacts"
for h in "${harnesses[@]}"; do
  echo "== fuzz $h for ${seconds}s"
  corpus=$out/corpus/$h
  mkdir -p "$corpus"
  log=$out/$h.log
  # The corpus folder first: what libFuzzer adds lands there and survives to the next run.
  if ! "$build/bin/fuzz_$h" "$corpus" "$out/seeds/$h" -max_total_time="$seconds" \
      -max_len="$(max_len "$h")" -timeout=10 -rss_limit_mb=2048 -print_final_stats=1 \
      -artifact_prefix="$out/artifacts/$h-" >"$log" 2>&1; then
    tail -n 60 "$log"
    echo "fuzz $h: FAILED (input under $out/artifacts, log $log)" >&2
    exit 1
  fi
  grep -E '^#[0-9]+.*DONE|^stat::number_of_executed_units' "$log" | tail -n 2
done
echo "fuzz: ${#harnesses[@]} harnesses clean"
