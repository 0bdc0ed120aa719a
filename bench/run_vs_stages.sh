#!/usr/bin/env bash
# `studio4d run` against the stage commands chained through files
# (segment -> masks on disk -> reconstruct -> meshes on disk -> texture) on
# the same synthetic take, truth calibration given to both so that only the
# frame path differs. Prints wall and CPU seconds of each and their ratio.
#   bench/run_vs_stages.sh [BUILD_DIR] [PRESET] [FRAMES]
set -euo pipefail
build=${1:-build}
preset=${2:-small}
frames=${3:-10}
bin=$build/bin/studio4d
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
export STUDIO4D_LOG_LEVEL=warn
"$bin" synth --preset "$preset" --frames "$frames" --calibration-frames 2 --out "$tmp/capture"
calib=$tmp/capture/truth/calib.json

timed() {  # timed NAME COMMAND...: prints "NAME wall_s cpu_s"
  local name=$1
  shift
  /usr/bin/time -f "$name %e %U %S" -o "$tmp/$name.time" "$@" >/dev/null
  awk '{printf "%s %.2f %.2f\n", $1, $2, $3 + $4}' "$tmp/$name.time"
}

stages() {
  "$bin" segment --capture "$tmp/capture" --out "$tmp/stages" --no-truth
  "$bin" reconstruct --capture "$tmp/capture" --calib "$calib" --masks "$tmp/stages/masks" \
    --out "$tmp/stages"
  "$bin" texture --capture "$tmp/capture" --calib "$calib" --meshes "$tmp/stages/meshes" \
    --masks "$tmp/stages/masks" --out "$tmp/stages_textured"
}
export -f stages
export bin tmp calib

s=$(timed stages bash -c stages)
r=$(timed run "$bin" run --capture "$tmp/capture" --calib "$calib" --out "$tmp/run")
echo "preset $preset, $frames frames, $(nproc) cores"
echo "$s"
echo "$r"
awk -v s="$s" -v r="$r" 'BEGIN {
  split(s, a, " "); split(r, b, " ");
  printf "stages / run: wall %.2fx, cpu %.2fx\n", a[2] / b[2], a[3] / b[3] }'
