#!/usr/bin/env bash
# Out-of-sample check of SLAM's tuned constants (issue 15, docs/slam.md "Out-of-sample check
# of the tuned constants"): the keyframe gap (5), the keyframe rotation limit (3 degrees), the
# stereo weight for unsynchronized depth (0.1) and the rolling-shutter readout (0.024 s) were
# chosen on fr1_rpy and roadway seed 7. This renders recordings none of them was chosen on
# (other seeds, both mounts, rolling-shutter and delayed-depth cameras), runs `minemap slam`
# once per value of a sweep of one constant (the others at their defaults), scores each run
# with `minemap eval ape --align se3` and prints one table.
#
# Usage: scripts/constants-study.sh DIR [GROUP...]
#   DIR     where recordings (DIR/rec/NAME) and runs (DIR/run/NAME/CONSTANT=VALUE) go; what is
#           there already is reused, so an interrupted study resumes.
#   GROUP   keyframes, stereo, readout, turn, shake (default: all five)
# Environment: MINEMAP (default build/bin/minemap), FRAMES (default 400), LENGTH (m, default
# 35), SEEDS (default "21 22 23"; keyframes: clear and handheld on the first two, dust, uneven
# light and weak texture on the third), STEREO_SEEDS and READOUT_SEEDS (default: the first
# two of SEEDS), SHAKE (the shake group's factor, default 5), NICE (default "nice -n 5"), TABLE_ONLY=1 (run nothing, tabulate what is there).
# Output: the table on stdout, also DIR/results-GROUPS.tsv (tab-separated; one file per set of
# groups, so that two instances may run side by side on different groups), and the ground
# truth's turns per frame (DIR/turns-GROUPS.tsv).
set -euo pipefail

if [[ $# -lt 1 || $1 == -h || $1 == --help ]]; then
  sed -n '2,/^set -euo/p' "$0" | grep '^#' | sed 's/^# \{0,1\}//'
  exit 0
fi
dir=$1
shift
groups=("$@")
[[ ${#groups[@]} -gt 0 ]] || groups=(keyframes stereo readout turn shake)
minemap=${MINEMAP:-build/bin/minemap}
frames=${FRAMES:-400}
length=${LENGTH:-35}
read -r -a seeds <<<"${SEEDS:-21 22 23}"
read -r -a stereo_seeds <<<"${STEREO_SEEDS:-${seeds[*]:0:2}}"
read -r -a readout_seeds <<<"${READOUT_SEEDS:-${seeds[*]:0:2}}"
table_only=${TABLE_ONLY:-0}
read -r -a nice_cmd <<<"${NICE:-nice -n 5}"
[[ -x $minemap ]] || {
  echo "constants-study: $minemap not found (build the minemap target first)" >&2
  exit 1
}
command -v jq >/dev/null || {
  echo "constants-study: needs jq" >&2
  exit 1
}
mkdir -p "$dir/rec" "$dir/run"
tag=$(IFS=-; echo "${groups[*]}")
results=$dir/results-$tag.tsv
turns_file=$dir/turns-$tag.tsv
printf 'recording\tmax_turn_deg\tframes_over_2deg\tover_3deg\tover_5deg\n' >"$turns_file"
printf 'recording\tconstant\tvalue\tape_rmse_m\tpercent_of_path\ttracked\tframes\tkeyframes\tslam_s\n' \
  >"$results"

# record NAME SIM-ARGS...: renders DIR/rec/NAME unless it is there.
record() {
  local name=$1
  shift
  local out=$dir/rec/$name
  [[ -f $out/metadata.json || $table_only == 1 ]] && return 0
  "${nice_cmd[@]}" "$minemap" -q sim roadway --length "$length" --frames "$frames" --force \
    --out "$out" "$@"
}

# run NAME CONSTANT VALUE DEFAULT SLAM-ARGS...: one SLAM run and its row of the table; with
# DEFAULT = 1 the value is the default, and the run is the recording's default run (one per
# recording, shared by its sweeps: the defaults are deterministic).
run() {
  local name=$1 constant=$2 value=$3 is_default=$4
  shift 4
  local rec=$dir/rec/$name out=$dir/run/$name/$constant=$value
  if [[ $is_default == 1 ]]; then
    out=$dir/run/$name/default
    set --
  fi
  if [[ ! -f $out/tracking.json && $table_only != 1 ]]; then
    local start=$SECONDS
    if ! "${nice_cmd[@]}" "$minemap" -q slam --dataset "$rec" --camera "$rec/camera.yaml" \
      --out "$out" "$@" >"$out.log" 2>&1; then
      mkdir -p "$out"
      echo "failed" >"$out/failed"
    fi
    echo $((SECONDS - start)) >"$out.seconds"
  fi
  local rmse=failed percent=- tracked=- total=- keyframes=-
  [[ $table_only == 1 && ! -f $out/tracking.json && ! -f $out/failed ]] && rmse="not run"
  if [[ -f $out/tracking.json ]]; then
    rmse=$("$minemap" -q eval ape "$rec/groundtruth.txt" "$out/trajectory.txt" --align se3 \
      --json | jq -r '.rmse')
    local path
    path=$(jq -r '.path_length_m' "$rec/metadata.json")
    percent=$(awk -v r="$rmse" -v p="$path" 'BEGIN { printf "%.3f", 100 * r / p }')
    rmse=$(awk -v r="$rmse" 'BEGIN { printf "%.4f", r }')
    tracked=$(jq -r '(.summary.states.tracked // 0) + (.summary.states.relocalized // 0)' \
      "$out/tracking.json")
    total=$(jq -r '.summary.frames' "$out/tracking.json")
    keyframes=$(jq -r '.summary.keyframes' "$out/tracking.json")
  fi
  [[ $is_default == 1 ]] && value="$value (default)"
  printf '%s\t%s\t%s\t%s\t%s\t%s\t%s\t%s\t%s\n' "$name" "$constant" "$value" "$rmse" "$percent" \
    "$tracked" "$total" "$keyframes" "$(cat "$out.seconds" 2>/dev/null || echo -)" >>"$results"
}

mkdir_runs() { mkdir -p "$dir/run/$1"; }

# turns NAME: how far the ground truth turns between frames (the rotation limit's input):
# the largest turn and the frames turned more than 2, 3 and 5 degrees since the previous one.
turns() {
  awk -v name="$1" '!/^#/ && NF == 8 {
      if (n++) {
        d = qx * $5 + qy * $6 + qz * $7 + qw * $8
        d = d < 0 ? -d : d
        d = d > 1 ? 1 : d
        a = 2 * atan2(sqrt(1 - d * d), d) * 180 / 3.14159265358979
        if (a > max) max = a
        if (a > 2) over2++
        if (a > 3) over3++
        if (a > 5) over5++
      }
      qx = $5; qy = $6; qz = $7; qw = $8
    }
    END { printf "%s\t%.2f\t%d\t%d\t%d\n", name, max, over2, over3, over5 }' \
    "$dir/rec/$1/groundtruth.txt" >>"$turns_file" 2>/dev/null || true
}
max_turn() { awk -v n="$1" -F '\t' '$1 == n { print $2; exit }' "$turns_file"; }

for group in "${groups[@]}"; do
  case $group in
    keyframes)
      # Today's camera (global shutter, depth with colour): the gap and the rotation limit,
      # clear air on both mounts and two seeds, dust, uneven light and weak texture on a third.
      first=${seeds[0]} second=${seeds[1]:-${seeds[0]}} other=${seeds[2]:-${seeds[0]}}
      for seed in "$first" "$second"; do
        record "clear-s$seed" --seed "$seed"
        record "handheld-s$seed" --seed "$seed" --mount handheld
      done
      record "dusty-s$other" --seed "$other" --preset dusty --dust 0.3
      record "uneven-s$other" --seed "$other" --light uneven
      record "weak-s$other" --seed "$other" --preset weak-texture
      # One of each kind first, the second seed last.
      names=("clear-s$first" "handheld-s$first" "dusty-s$other" "uneven-s$other" "weak-s$other")
      [[ $second == "$first" ]] || names+=("clear-s$second" "handheld-s$second")
      for name in "${names[@]}"; do
        mkdir_runs "$name"
        turns "$name"
        for gap in 0 3 5 8; do
          run "$name" gap "$gap" "$([[ $gap == 5 ]] && echo 1 || echo 0)" --min-keyframe-gap "$gap"
        done
        # The limit only acts on frames that turn more than it (SLAM's own estimate of the
        # turn, within a fraction of a degree of the truth on a tracked frame): where no frame
        # of the ground truth turns 1.5 degrees, every value of the sweep is the default run.
        if awk -v m="$(max_turn "$name")" 'BEGIN { exit !(m < 1.5) }'; then
          printf '%s\trotation\tinert: max turn %s deg/frame\t-\t-\t-\t-\t-\t-\n' "$name" \
            "$(max_turn "$name")" >>"$results"
          continue
        fi
        for deg in 0 2 3 5; do
          run "$name" rotation "$deg" "$([[ $deg == 3 ]] && echo 1 || echo 0)" \
            --max-keyframe-rotation "$deg"
        done
      done
      ;;
    stereo)
      # Depth taken after colour (TUM fr1: up to 17 ms, median 8 ms): the stereo weight.
      for seed in "${stereo_seeds[@]}"; do
        record "delay8-s$seed" --seed "$seed" --mount handheld --depth-delay 0.008
        record "delay15-s$seed" --seed "$seed" --mount handheld --depth-delay 0.015
        for name in "delay8-s$seed" "delay15-s$seed"; do
          mkdir_runs "$name"
          turns "$name"
          for w in 0.03 0.1 0.3 1.0; do
            run "$name" stereo_weight "$w" "$([[ $w == 0.1 ]] && echo 1 || echo 0)" \
              --stereo-weight "$w"
          done
        done
      done
      ;;
    readout)
      # A rolling-shutter colour camera: the readout the correction assumes, against the truth.
      for seed in "${readout_seeds[@]}"; do
        record "rs24-s$seed" --seed "$seed" --mount handheld --readout 0.024
        record "rs33-s$seed" --seed "$seed" --mount handheld --readout 0.033
        for name in "rs24-s$seed" "rs33-s$seed"; do
          mkdir_runs "$name"
          turns "$name"
        done
        for r in 0 0.012 0.024 0.036; do
          run "rs24-s$seed" readout "$r" "$([[ $r == 0.024 ]] && echo 1 || echo 0)" --readout "$r"
        done
        for r in 0 0.0165 0.024 0.033 0.0495; do
          run "rs33-s$seed" readout "$r" "$([[ $r == 0.033 ]] && echo 1 || echo 0)" --readout "$r"
        done
      done
      ;;
    turn)
      # The roadways turn at most 1 degree per frame (handheld wobble); fr1_rpy turns 1-6. The
      # turn on the spot of --out-and-back (0.9 rad/s at its peak) with the handheld wobble
      # comes nearest: the readout there, and the rotation limit where a frame turns enough.
      seed=${readout_seeds[-1]}
      name=turn-rs33-s$seed
      length=12 record "$name" --seed "$seed" --mount handheld --out-and-back --readout 0.033
      mkdir_runs "$name"
      turns "$name"
      for r in 0 0.0165 0.033 0.0495; do
        run "$name" readout "$r" "$([[ $r == 0.033 ]] && echo 1 || echo 0)" --readout "$r"
      done
      if awk -v m="$(max_turn "$name")" 'BEGIN { exit !(m >= 1.5) }'; then
        for deg in 0 2 3 5; do
          run "$name" rotation "$deg" "$([[ $deg == 3 ]] && echo 1 || echo 0)" \
            --max-keyframe-rotation "$deg"
        done
      fi
      ;;
    shake)
      # A hand that shakes the camera (`sim roadway --shake`, turn rates times SHAKE, default 5:
      # fr1_rpy-like, several degrees per frame): the rotation limit where it acts, on every
      # seed with today's camera, and on the first two with depth taken 8 ms after colour (the
      # misregistered depth the limit guards against, as in TUM fr1).
      factor=${SHAKE:-5}
      for seed in "${seeds[@]}"; do
        record "shake$factor-s$seed" --seed "$seed" --mount handheld --shake "$factor"
      done
      for seed in "${stereo_seeds[@]}"; do
        record "shake$factor-delay8-s$seed" --seed "$seed" --mount handheld --shake "$factor" \
          --depth-delay 0.008
      done
      names=()
      for seed in "${seeds[@]}"; do names+=("shake$factor-s$seed"); done
      for seed in "${stereo_seeds[@]}"; do names+=("shake$factor-delay8-s$seed"); done
      for name in "${names[@]}"; do
        mkdir_runs "$name"
        turns "$name"
        for deg in 0 2 3 5; do
          run "$name" rotation "$deg" "$([[ $deg == 3 ]] && echo 1 || echo 0)" \
            --max-keyframe-rotation "$deg"
        done
      done
      ;;
    *)
      echo "constants-study: unknown group '$group' (keyframes, stereo, readout, turn, shake)" >&2
      exit 1
      ;;
  esac
done

column -t -s $'\t' "$results"
echo
column -t -s $'\t' "$turns_file"
