#!/usr/bin/env bash
# End-to-end workloads on the studio preset (13 cameras at 1624x1236), the
# truth calibration given, on every core of this machine:
#   quality  `studio4d run`: full-resolution masks, 5 mm voxels, graph-cut
#            atlas texture, the 5 mm hull's 250k triangles decimated to
#            run's default 100k, GLBs written, over a take of QUALITY_FRAMES
#            frames (the rendered frames looped, bench/loop_take.sh: the
#            first frames of a run pay for the pages its buffers fault in,
#            a second a frame on this VM, and a take of a few seconds is
#            what a studio runs); twice: the colour PNG take, and the raw
#            Bayer one (its PNG mosaics decode in a third of the time, and
#            the 13 decodes are a fifth of a colour frame)
#   live     `studio4d live`: the take replayed at 25 fps for 20 s (looped),
#            half-resolution masks, 1 cm voxels, vertex colours, nothing written;
#            twice: the take stored as colour PNGs, and the same scene stored
#            as raw RGGB mosaics (synth --format bayer), replayed raw
# Prints per-stage ms per frame (median, p95), frames per second, peak RSS
# and the core count. The synthetic take is rendered once into
# BUILD/bench-data/ and reused.
# Usage: bench/end_to_end.sh [BUILD_DIR] [FRAMES] [LIVE_SECONDS] [QUALITY_FRAMES]
set -euo pipefail
build=${1:-build}
frames=${2:-6}
live_seconds=${3:-20}
quality_frames=${4:-100}
bin=$build/bin/studio4d
data=$build/bench-data/studio-$frames
if [ ! -f "$data/capture.json" ]; then
  echo "end_to_end: rendering the studio preset, $frames frames, into $data (once)" >&2
  rm -rf "$data.partial"
  mkdir -p "$(dirname "$data")"
  "$bin" synth --preset studio --frames "$frames" --calibration-frames 2 \
    --out "$data.partial" >/dev/null
  mv "$data.partial" "$data"
fi
if [ ! -f "$data-bayer/capture.json" ]; then
  echo "end_to_end: rendering it again as raw Bayer mosaics into $data-bayer (once)" >&2
  rm -rf "$data-bayer.partial"
  "$bin" synth --preset studio --frames "$frames" --calibration-frames 2 --format bayer \
    --out "$data-bayer.partial" >/dev/null
  mv "$data-bayer.partial" "$data-bayer"
fi
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
export STUDIO4D_LOG_LEVEL=warn

echo "== end-to-end, studio preset ($frames frames, 13 x 1624x1236), $(nproc) cores"
bash "$(dirname "$0")/loop_take.sh" "$data" "$quality_frames" "$tmp/take"
/usr/bin/time -f '%e %M' -o "$tmp/quality.time" \
  "$bin" run --capture "$tmp/take" --calib "$data/truth/calib.json" --out "$tmp/quality" \
  --voxel 0.005 --texture atlas >/dev/null
rm -rf "$tmp/take"
bash "$(dirname "$0")/loop_take.sh" "$data-bayer" "$quality_frames" "$tmp/take-bayer"
/usr/bin/time -f '%e %M' -o "$tmp/quality-bayer.time" \
  "$bin" run --capture "$tmp/take-bayer" --calib "$data-bayer/truth/calib.json" \
  --out "$tmp/quality-bayer" --voxel 0.005 --texture atlas >/dev/null
rm -rf "$tmp/take-bayer"
/usr/bin/time -f '%e %M' -o "$tmp/live.time" \
  "$bin" live --capture "$data" --calib "$data/truth/calib.json" --paced 25 --loop \
  --seconds "$live_seconds" --report "$tmp/live.json" >/dev/null
/usr/bin/time -f '%e %M' -o "$tmp/live-bayer.time" \
  "$bin" live --capture "$data-bayer" --calib "$data-bayer/truth/calib.json" --paced 25 \
  --loop --seconds "$live_seconds" --report "$tmp/live-bayer.json" >/dev/null

python3 - "$tmp" "$frames" <<'EOF'
import json, os, statistics, sys
tmp, rendered = sys.argv[1], int(sys.argv[2])
def pct(values, q):
    v = sorted(values)
    return v[min(len(v) - 1, int(q * (len(v) - 1) + 0.5))] if v else 0.0
def time_file(name):
    wall, rss_kb = open(os.path.join(tmp, name)).read().split()[-2:]
    return float(wall), int(rss_kb) / 1024
def print_quality(name, what):
    run = json.load(open(os.path.join(tmp, name, 'report.json')))
    frames = [f for f in run['frames'] if f['ok'] and not f['empty']]
    wall, rss = time_file(name + '.time')
    triangles = statistics.median([f['triangles'] for f in frames])
    mb = statistics.median([f['bytes'] for f in frames]) / 1e6
    decimate = run['options'].get('decimate', 0)
    print(f"quality ({what}; run: masks at full size, 5 mm, atlas): {len(frames)} frames "
          f"({rendered} rendered, looped), {wall:.1f} s wall in all, peak RSS {rss:.0f} MiB")
    print(f"  meshes   {triangles:.0f} triangles a frame (--decimate {decimate}), "
          f"GLB {mb:.2f} MB a frame (median)")
    for stage in ['segment', 'hull', 'cleanup', 'texture', 'write', 'total']:
        values = [f['ms'].get(stage, 0) for f in frames]
        print(f"  {stage:8s} median {statistics.median(values):7.1f} ms  "
              f"p95 {pct(values, 0.95):7.1f} ms")
    frames_s = run.get('frames_seconds', 0)
    if frames_s:
        print(f"  frames   {frames_s / len(frames):.3f} s a frame wall once set up "
              f"({len(frames) / frames_s:.2f} fps), {run['seconds'] / len(frames):.3f} s "
              f"with the set-up ({run['setup_seconds']:.1f} s)")
print_quality('quality', 'colour take')
print_quality('quality-bayer', 'raw Bayer take')
def print_live(name, what):
    live = json.load(open(os.path.join(tmp, name + '.json')))
    wall, rss = time_file(name + '.time')
    lat = live['latency_ms']
    print(f"live ({what}: half-size masks, 1 cm, vertex colours): offered "
          f"{live['frames_offered']} at {live['fps_offered']:g} fps, done "
          f"{live['frames_done']}, dropped {live['frames_dropped']}, "
          f"{live['fps_achieved']:.2f} fps achieved, peak RSS {rss:.0f} MiB")
    print(f"  latency  p50 {lat['p50']:.1f} ms  p95 {lat['p95']:.1f} ms  max {lat['max']:.1f} ms")
    cpu = live.get('cpu_ms_per_frame', 0)
    if cpu:
        print(f"  cpu      {cpu:.1f} ms a frame, all threads: "
              f"{1000 * live['threads'] / cpu:.1f} fps on {live['threads']} cores nobody "
              f"else uses")
    for stage, s in live['stage_ms'].items():
        print(f"  {stage:8s} median {s['p50']:7.1f} ms  p95 {s['p95']:7.1f} ms")
print_live('live', 'colour take')
print_live('live-bayer', 'raw Bayer take')
EOF
