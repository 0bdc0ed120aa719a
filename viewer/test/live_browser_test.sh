#!/usr/bin/env bash
# Browser test of `studio4d live --port`: replays a tiny synthetic capture
# (looped, 10 fps), and checks in headless Chromium that the viewer shows
# the models as they are made (live_browser_test.mjs). Run by ctest as
# viewer/live_browser_test with STUDIO4D set to the binary.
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
  echo "live_browser_test: /usr/bin/chromium is missing; run scripts/install-deps.sh" >&2
  exit 1
fi
export STUDIO4D_LOG_LEVEL=warn
"$bin" synth --preset tiny --frames 4 --calibration-frames 4 --background-frames 3 \
  --out "$tmp/capture" >/dev/null
# The log exists before the server starts: the background child opens it,
# and the polling below may read it first.
: >"$tmp/live.log"
"$bin" live --capture "$tmp/capture" --calib "$tmp/capture/truth/calib.json" \
  --paced 10 --loop --seconds 120 --voxel 0.02 --port 0 --report "$tmp/live.json" \
  >"$tmp/live.log" 2>&1 &
server=$!
url=""
for _ in $(seq 300); do
  url=$(sed -n 's/^studio4d live: streaming at \(http:[^ ]*\)$/\1/p' "$tmp/live.log")
  [ -n "$url" ] && break
  kill -0 "$server" 2>/dev/null || break
  sleep 0.1
done
if [ -z "$url" ]; then
  echo "live_browser_test: studio4d live printed no URL:" >&2
  cat "$tmp/live.log" >&2
  exit 1
fi
status=0
"$node" "$here/live_browser_test.mjs" "$url" "$tmp" || status=$?
if [ -n "${STUDIO4D_KEEP_SHOTS:-}" ]; then
  mkdir -p "$STUDIO4D_KEEP_SHOTS"
  cp "$tmp"/live_*.png "$STUDIO4D_KEEP_SHOTS"/ 2>/dev/null || true
fi
kill -0 "$server" 2>/dev/null || { echo "live_browser_test: studio4d live died" >&2; cat "$tmp/live.log" >&2; status=1; }
# Ctrl-C ends the replay early; the report is still written.
kill -INT "$server"
for _ in $(seq 100); do [ -f "$tmp/live.json" ] && break; sleep 0.1; done
if [ -f "$tmp/live.json" ]; then
  echo "live.json: $(tr -d '\n ' <"$tmp/live.json" | head -c 300)"
else
  echo "live_browser_test: no live.json after Ctrl-C" >&2
  status=1
fi
exit $status
