#!/usr/bin/env bash
# Browser test of `studio4d view`: makes a tiny synthetic result with
# `studio4d run` (synth + run against the true calibration: textured GLBs,
# sequence.json, report.html), serves it, renders the CPU references (mask and
# colours) and runs browser_test.mjs in headless Chromium. Run by ctest as
# viewer/browser_test with STUDIO4D set to the binary. sequence.json starts
# with 2 of the run's 4 frames; the browser test adds the rest while the viewer
# plays, as a run still writing would.
set -euo pipefail
bin=${STUDIO4D:?set STUDIO4D to the studio4d binary}
node=${NODE:-node}
here=$(cd "$(dirname "$0")" && pwd)
tmp=$(mktemp -d)
server=""
cleanup() {
  if [ -n "$server" ]; then kill "$server" 2>/dev/null || true; wait "$server" 2>/dev/null || true; fi
  rm -rf "$tmp"
}
trap cleanup EXIT
if [ ! -x /usr/bin/chromium ]; then
  echo "browser_test: /usr/bin/chromium is missing; run scripts/install-deps.sh" >&2
  exit 1
fi
export STUDIO4D_LOG_LEVEL=warn
start=$(date +%s%N)
secs() {  # seconds since start, one decimal
  local tenths=$((($(date +%s%N) - start) / 100000000))
  echo "$((tenths / 10)).$((tenths % 10))"
}

"$bin" synth --preset tiny --frames 4 --calibration-frames 4 --background-frames 3 \
  --out "$tmp/capture"
"$bin" run --capture "$tmp/capture" --calib "$tmp/capture/truth/calib.json" \
  --out "$tmp/result" --voxel 0.02
mv "$tmp/result/sequence.json" "$tmp/sequence_full.json"
"$node" "$here/make_sequence.mjs" "$tmp/sequence_full.json" "$tmp/result" 2
echo "fixture ready after $(secs) s"

# Camera k: the third of the rig, frame 2.
camera=$("$node" -e 'console.log(JSON.parse(require("fs").readFileSync(process.argv[1])).cameras[2].name)' \
  "$tmp/capture/truth/calib.json")
frame=2
mesh="$tmp/result/meshes/$(printf '%06d' $frame).glb"
"$bin" render --mesh "$mesh" --calib "$tmp/capture/truth/calib.json" --camera "$camera" \
  --out "$tmp/cpu_mask.png" --mask --no-distortion
"$bin" render --mesh "$mesh" --calib "$tmp/capture/truth/calib.json" --camera "$camera" \
  --out "$tmp/cpu_mask_distorted.png" --mask
"$bin" render --mesh "$mesh" --calib "$tmp/capture/truth/calib.json" --camera "$camera" \
  --out "$tmp/cpu_color.png" --no-distortion

# The log exists before the server starts: the background child opens it,
# and the polling below may read it first.
: >"$tmp/view.log"
"$bin" view "$tmp/result" --port 0 >"$tmp/view.log" 2>&1 &
server=$!
url=""
for _ in $(seq 100); do
  url=$(sed -n 's/^studio4d view: serving .* at \(http:[^ ]*\)$/\1/p' "$tmp/view.log")
  [ -n "$url" ] && break
  kill -0 "$server" 2>/dev/null || break
  sleep 0.1
done
if [ -z "$url" ]; then
  echo "browser_test: studio4d view printed no URL:" >&2
  cat "$tmp/view.log" >&2
  exit 1
fi
case "$url" in
  http://127.0.0.1:*) ;;
  *) echo "browser_test: not on loopback by default: $url" >&2; exit 1 ;;
esac
echo "server at $url after $(secs) s"

mkdir -p "$tmp/shots"
status=0
"$node" "$here/browser_test.mjs" "$url" "$camera" "$frame" "$tmp/cpu_mask.png" \
  "$tmp/cpu_mask_distorted.png" "$tmp/cpu_color.png" "$tmp/shots" "$tmp/sequence_full.json" \
  "$tmp/result" ||
  status=$?
# Keep the pictures for a person to look at when asked to.
if [ -n "${STUDIO4D_KEEP_SHOTS:-}" ]; then
  mkdir -p "$STUDIO4D_KEEP_SHOTS"
  cp "$tmp"/shots/*.png "$tmp"/cpu_*.png "$STUDIO4D_KEEP_SHOTS"/
fi
kill -0 "$server" 2>/dev/null || { echo "browser_test: the server died" >&2; status=1; }
echo "browser_test: $(secs) s in all"
exit $status
