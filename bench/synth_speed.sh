#!/usr/bin/env bash
# Times `studio4d synth` (wall clock, CPU, peak memory) for the issue's two
# workloads and a memory-flatness check (peak RSS at two take lengths).
# Usage: bench/synth_speed.sh [BUILD_DIR] [studio]   (studio: also the 250-frame run)
set -euo pipefail
build=${1:-build}
bin="$build/bin/studio4d"
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT

run() {  # run LABEL ARGS...
  local label=$1
  shift
  /usr/bin/time -f "%e %U %S %M" -o "$tmp/time" "$bin" synth --out "$tmp/capture" "$@" \
    >/dev/null 2>&1
  read -r wall user sys rss <"$tmp/time"
  printf '%-34s wall %7.1f s  cpu %7.1f s  peak RSS %6.0f MiB\n' "$label" "$wall" \
    "$(echo "$user + $sys" | bc)" "$(echo "$rss / 1024" | bc)"
  rm -rf "$tmp/capture"
}

echo "machine: $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs)"
echo "load before: $(cut -d' ' -f1-3 /proc/loadavg)"
run "small, 10 frames" --preset small --frames 10
run "small, 25 frames" --preset small --frames 25
run "small, 50 frames" --preset small --frames 50
if [ "${2:-}" = studio ]; then
  run "studio, 25 frames" --preset studio --frames 25
  run "studio, 250 frames" --preset studio --frames 250
fi
echo "load after: $(cut -d' ' -f1-3 /proc/loadavg)"
