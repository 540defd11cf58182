#!/usr/bin/env bash
# Runs every benchmark binary in the build folder and keeps JSON results in
# <build>/bench-results/ for the notes and the report.
set -euo pipefail
build_dir=${1:-build}
out="$build_dir/bench-results"
mkdir -p "$out"
for bench in "$build_dir"/bin/bench_*; do
  [ -x "$bench" ] || continue
  name=$(basename "$bench")
  echo "== $name"
  "$bench" --benchmark_out="$out/$name.json" --benchmark_out_format=json
done
