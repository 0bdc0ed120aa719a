#!/usr/bin/env bash
# The long-run memory record (docs/BENCHMARKS.md "Long run"): `studio4d run`
# over a take of FRAMES frames with its resident memory sampled every second
# into OUT/rss.csv (seconds, VmRSS KiB, frames done), then peak and the RSS
# after each tenth of the frames, to see whether memory grows with frames.
#
# A take of FRAMES frames made from the rendered frames of CAPTURE looped
# (bench/loop_take.sh).
#   bench/long_run_rss.sh STUDIO4D CAPTURE FRAMES OUT [run options...]
set -euo pipefail
bin=${1:?studio4d binary}
capture=$(cd "${2:?capture folder}" && pwd)
frames=${3:?number of frames}
out=${4:?output folder}
shift 4
mkdir -p "$out"
take=$out/take
rm -rf "$out/result"
bash "$(dirname "$0")/loop_take.sh" "$capture" "$frames" "$take"

STUDIO4D_LOG_LEVEL=info nice -n 10 "$bin" run --capture "$take" \
  --calib "$capture/truth/calib.json" --out "$out/result" "$@" >"$out/run.log" 2>&1 &
pid=$!
echo "seconds,rss_kib,frames_done" >"$out/rss.csv"
start=$(date +%s)
while kill -0 "$pid" 2>/dev/null; do
  rss=$(awk '/^VmRSS:/ {print $2}' "/proc/$pid/status" 2>/dev/null || true)
  done_frames=$( (ls "$out/result/records" 2>/dev/null || true) | wc -l)
  [ -n "$rss" ] && echo "$(($(date +%s) - start)),$rss,$done_frames" >>"$out/rss.csv"
  sleep 1
done
wait "$pid"
echo "exit 0 after $(($(date +%s) - start)) s"
# Peak, and the lowest and highest RSS over each tenth of the frames (once
# the first frame is done: before it, the set-up is still loading).
awk -F, -v n="$frames" 'NR > 1 {
    if ($2 > peak) { peak = $2; at = $3 }
    if ($3 < 1) next
    t = int(($3 - 1) * 10 / n)
    if (!(t in lo) || $2 < lo[t]) lo[t] = $2
    if ($2 > hi[t]) hi[t] = $2
  }
  END {
    for (t = 0; t < 10; ++t) if (t in lo)
      printf "frames %3d-%3d: RSS %7.1f - %7.1f MiB\n", t * n / 10 + 1, (t + 1) * n / 10, lo[t] / 1024, hi[t] / 1024
    printf "peak %.1f MiB (at %d frames done)\n", peak / 1024, at
  }' "$out/rss.csv"
grep -E '^(frames|per frame|meshes) ' "$out/run.log" || true
