#!/usr/bin/env bash
# Bad takes through `studio4d run`, as a user meets them (docs/robustness.md,
# "studio4d run"):
#  - a corrupt image mid-take (truncated, or a CRC error inside the data):
#    its frame is skipped with one warning naming the file, the other frames
#    are the clean run's byte for byte; --strict fails with one line; with
#    the image repaired a rerun redoes that frame only and ends as the clean
#    run;
#  - a camera missing frames (one file, or the camera's whole folder): one
#    line naming the camera and the frame, before anything is written;
#  - a calibration that cannot be solved (a camera never sees the board):
#    one line naming the camera, and no calib.json or mesh.
# Run by ctest as pipeline/faults_test with STUDIO4D set to the binary.
set -u
bin=${STUDIO4D:?set STUDIO4D to the studio4d binary}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
. "$(dirname "$0")/fault_test_lib.sh"

"$bin" synth --out "$tmp/take" --preset tiny --frames 4 --calibration-frames 10 \
  --background-frames 2 --seed 3 >/dev/null 2>&1 || {
  echo "FAIL: synth" >&2
  exit 1
}
run() {  # run TAKE OUT [ARGS...]: stdout and stderr to $tmp/stdout, $tmp/stderr
  local take=$1 out=$2
  shift 2
  "$bin" run --capture "$take" --calib "$tmp/take/truth/calib.json" --voxel 0.03 \
    --threads 2 --out "$out" "$@" >"$tmp/stdout" 2>"$tmp/stderr"
}
one_line() {  # one_line FRAGMENT: stderr is one line holding FRAGMENT
  [ "$(grep -c . "$tmp/stderr")" -eq 1 ] && grep -qF -- "$1" "$tmp/stderr" || {
    sed 's/^/    /' "$tmp/stderr" >&2
    return 1
  }
}
run "$tmp/take" "$tmp/clean"
check "clean run" [ -f "$tmp/clean/sequence.json" ]

# A corrupt image mid-take, two ways, in the take itself (run.json names
# the capture's folder).
image=$tmp/take/frames/cam02/000001.png
cp "$image" "$tmp/good.png"
for how in truncated crc; do
  if [ $how = truncated ]; then
    head -c 3000 "$tmp/good.png" >"$image"
  else
    python3 - "$image" <<'PY'
import sys
p = sys.argv[1]
b = bytearray(open(p, "rb").read())
b[b.index(b"IDAT") + 40] ^= 0x5A  # a CRC error inside the image data
open(p, "wb").write(bytes(b))
PY
  fi
  run "$tmp/take" "$tmp/out_$how"
  code=$?
  check "$how image: the run succeeds (exit $code)" [ "$code" -eq 0 ]
  check "$how image: one warning naming the file" one_line "frame 1 skipped: cam02: $image:"
  check "$how image: its frame has no mesh" test ! -e "$tmp/out_$how/meshes/000001.glb"
  for frame in 000000 000002 000003; do
    check "$how image: frame $frame is the clean run's" \
      cmp -s "$tmp/clean/meshes/$frame.glb" "$tmp/out_$how/meshes/$frame.glb"
  done
  check "$how image: sequence.json lists 3 frames" \
    [ "$(grep -c '"file": "meshes/' "$tmp/out_$how/sequence.json")" -eq 3 ]
  check "$how image: report.json counts it skipped" \
    grep -q '"frames_skipped": 1' "$tmp/out_$how/report.json"
  run "$tmp/take" "$tmp/out_$how" --strict
  code=$?
  check "$how image: --strict fails (exit $code)" [ "$code" -eq 1 ]
  check "$how image: --strict says why in one error line" \
    bash -c "[ \$(grep -c 'error:' '$tmp/stderr') -eq 1 ] && grep -q 'error: --strict: 1 skipped' '$tmp/stderr'"
  cp "$tmp/good.png" "$image"
  run "$tmp/take" "$tmp/out_$how"
  check "$how image repaired: only its frame is redone" [ "$(reused "$tmp/out_$how")" -eq 3 ]
  check "$how image repaired: the clean run's outputs" same_outputs "$tmp/clean" "$tmp/out_$how"
done

# A camera missing frames: refused before anything is written.
cp -r "$tmp/take" "$tmp/bad"
rm "$tmp/bad/frames/cam01/000002.png"
run "$tmp/bad" "$tmp/out_missing"
code=$?
check "a missing frame fails (exit $code)" [ "$code" -eq 1 ]
check "in one line naming camera and frame" one_line "camera 'cam01' lacks frames frame 2"
check "before anything is written" test ! -e "$tmp/out_missing"
rm -r "$tmp/bad/frames/cam01"
run "$tmp/bad" "$tmp/out_missing"
code=$?
check "a camera without frames fails (exit $code)" [ "$code" -eq 1 ]
check "in one line naming the camera" one_line "cam01"
check "before anything is written" test ! -e "$tmp/out_missing"
rm -rf "$tmp/bad"

# A calibration that cannot be solved: cam03's board images show the empty
# studio.
cp -r "$tmp/take" "$tmp/bad"
for image in "$tmp/bad/calibration/cam03/"*.png; do
  cp "$tmp/take/background/cam03/000000.png" "$image"
done
"$bin" run --capture "$tmp/bad" --voxel 0.03 --threads 2 --out "$tmp/out_calib" \
  >"$tmp/stdout" 2>"$tmp/stderr"
code=$?
check "an unsolvable calibration fails (exit $code)" [ "$code" -eq 1 ]
check "in one line naming the camera" one_line "camera cam03: the 11x8 board was found in 0 of 10 images"
check "no calib.json" test ! -e "$tmp/out_calib/calib.json"
check "no mesh" bash -c "[ -z \"\$(find '$tmp/out_calib' -name '*.glb' 2>/dev/null)\" ]"
check "and no result folder (it held nothing)" test ! -e "$tmp/out_calib"

echo "faults_test: $passes passed, $failures failed"
[ "$failures" -eq 0 ]
