#!/usr/bin/env bash
# Recording throughput over real GigE Vision: N Aravis camera simulators
# (arv-fake-gv-camera-0.8) in a network namespace of its own, recorded by
# `studio4d record` to a folder on disk; prints record's summary (frames,
# MB/s, drops) for docs/BENCHMARKS.md. Needs root (ip netns).
# Usage: bench/record_throughput.sh [BUILD_DIR] [CAMERAS] [SECONDS] [WxH] [FPS] [FORMAT] [OUT_PARENT]
set -euo pipefail
build=${1:-build}
cameras=${2:-2}
seconds=${3:-10}
size=${4:-1624x1236}
fps=${5:-25}
format=${6:-BayerRG8}
parent=${7:-/tmp}
width=${size%x*}
height=${size#*x}
ns="s4d-bench-$$"
work=$(mktemp -d "$parent/s4d-record-bench.XXXXXX")
pids=()
cleanup() {
  for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; done
  wait 2>/dev/null || true
  ip netns del "$ns" 2>/dev/null || true
  rm -rf "$work"
}
trap cleanup EXIT
ip netns add "$ns"
ip -n "$ns" link set lo up
cams=""
for i in $(seq 0 $((cameras - 1))); do
  addr="127.0.0.$((i + 2))"
  ip -n "$ns" addr add "$addr/8" dev lo
  ip netns exec "$ns" arv-fake-gv-camera-0.8 -i "$addr" -s "BENCH$i" >/dev/null 2>&1 &
  pids+=($!)
  cams+="${cams:+, }{\"name\": \"cam$(printf %02d "$i")\", \"id\": \"$addr\"}"
done
cat >"$work/RIG.json" <<JSON
{"fps": $fps, "pixel_format": "$format", "width": $width, "height": $height,
 "cameras": [$cams]}
JSON
sleep 1
echo "== $cameras cameras x $fps fps x ${width}x${height} $format, $seconds s, to $parent ($(nproc) cores, load $(cut -d' ' -f1-3 /proc/loadavg))"
ip netns exec "$ns" "$build/bin/studio4d" record --config "$work/RIG.json" \
  --out "$work/take" --seconds "$seconds" 2>&1 | grep -v "recording:"
du -sh "$work/take" | cut -f1 | sed 's/^/on disk: /'
