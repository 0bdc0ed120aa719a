#!/usr/bin/env bash
# Kill and resume: a real `studio4d run` on a tiny synthetic take, killed with
# SIGKILL at several points and started again with the same arguments, ends
# with the outputs of an uninterrupted run byte for byte: meshes, masks,
# calib.json, run.json and sequence.json. report.json must match once its
# timings and reuse counts are taken out; report.html (timing plots) and the
# per-frame records (resume's bookkeeping, with each frame's timings) are not
# compared, only that every frame has one. Also: outputs do not depend on the thread count, a folder
# of another take is refused, and a changed option or input frame redoes what
# it affects and nothing else.
#
# STUDIO4D_TEST_KILL_AT_WRITE=N makes the binary kill itself (SIGKILL) at its
# N-th atomic file write, after the temporary is written and before the
# rename: each N is a different moment of the run, and the worst one there.
# Run by ctest as pipeline/resume_test with STUDIO4D set to the binary.
set -u
bin=${STUDIO4D:?set STUDIO4D to the studio4d binary}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
. "$(dirname "$0")/fault_test_lib.sh"  # check, same_outputs, reused

killed_run() {  # killed_run N ARGS...: the run, killed at its N-th write; exit code
  local n=$1
  shift
  STUDIO4D_TEST_KILL_AT_WRITE=$n "$bin" "$@" >/dev/null 2>&1
  echo $?
}

"$bin" synth --out "$tmp/take" --preset tiny --frames 4 --calibration-frames 4 \
  --background-frames 2 --seed 3 >/dev/null 2>&1 || {
  echo "FAIL: synth" >&2
  exit 1
}
common=(run --capture "$tmp/take" --calib "$tmp/take/truth/calib.json" --voxel 0.03
  --save-masks)
args=("${common[@]}" --threads 2)
"$bin" "${args[@]}" --out "$tmp/clean" >/dev/null 2>&1
check "clean run" [ -f "$tmp/clean/sequence.json" ]
check "clean run has 4 meshes" [ "$(ls "$tmp/clean/meshes" | wc -l)" -eq 4 ]

# Outputs are a function of the inputs only: one thread gives the same bytes.
"$bin" "${common[@]}" --threads 1 --out "$tmp/one_thread" >/dev/null 2>&1
check "1 thread = 2 threads" same_outputs "$tmp/clean" "$tmp/one_thread"

# Every file of the run is one atomic write, run.json two (after the
# calibration and after the setup): the last write is report.html.
writes=$(($(find "$tmp/clean" -type f | wc -l) + 1))
# calib.json; run.json; the first mesh; frame 0's record (after its masks);
# a later frame; sequence.json; report.html.
for n in 1 2 4 10 20 $((writes - 2)) "$writes"; do
  out="$tmp/kill$n"
  # (bash would report each kill on stderr: the run is meant to die)
  code=$(killed_run "$n" "${args[@]}" --out "$out" 2>/dev/null)
  check "killed at write $n (exit $code)" [ "$code" -eq 137 ]
  check "a temporary is left at write $n" [ -n "$(find "$out" -name '.*tmp*')" ]
  "$bin" "${args[@]}" --out "$out" >/dev/null 2>&1
  check "resumed after write $n" same_outputs "$tmp/clean" "$out"
done
check "frames done before the kill are kept" [ "$(reused "$tmp/kill20")" -ge 1 ]

# Killed twice: during the run and again during its resume.
out="$tmp/twice"
code=$(killed_run 13 "${args[@]}" --out "$out" 2>/dev/null)
check "killed once (exit $code)" [ "$code" -eq 137 ]
code=$(killed_run 5 "${args[@]}" --out "$out" 2>/dev/null)
check "killed again while resuming (exit $code)" [ "$code" -eq 137 ]
"$bin" "${args[@]}" --out "$out" >/dev/null 2>&1
check "killed twice, resumed" same_outputs "$tmp/clean" "$out"

# A finished run started again redoes nothing.
"$bin" "${args[@]}" --out "$out" >/dev/null 2>&1
check "a finished run is kept whole" [ "$(reused "$out")" -eq 4 ]
check "and stays the same" same_outputs "$tmp/clean" "$out"

# Another take into the same folder: refused, one line naming it, nothing
# touched.
"$bin" synth --out "$tmp/other" --preset tiny --frames 2 --calibration-frames 4 \
  --background-frames 2 --seed 4 >/dev/null 2>&1
"$bin" run --capture "$tmp/other" --calib "$tmp/other/truth/calib.json" --voxel 0.03 \
  --out "$out" >"$tmp/stdout" 2>"$tmp/stderr"
code=$?
check "another take is refused" [ "$code" -ne 0 ]
check "in one line" [ "$(grep -c . "$tmp/stderr")" -eq 1 ]
check "naming the take" grep -q "another take (capture $tmp/take)" "$tmp/stderr"
check "leaving the results intact" same_outputs "$tmp/clean" "$out"

# A changed option redoes every frame; a changed input frame only itself.
"$bin" "${args[@]}" --jpeg-quality 80 --out "$out" >/dev/null 2>&1
check "a changed option redoes every frame" [ "$(reused "$out")" -eq 0 ]
check "and changes the meshes" bash -c "! cmp -s '$tmp/clean/meshes/000001.glb' '$out/meshes/000001.glb'"
"$bin" "${args[@]}" --out "$out" >/dev/null 2>&1
check "the option set back redoes every frame" [ "$(reused "$out")" -eq 0 ]
check "and gives the first run's outputs" same_outputs "$tmp/clean" "$out"
cp "$tmp/take/frames/cam01/000001.png" "$tmp/keep.png"
cp "$tmp/take/frames/cam01/000002.png" "$tmp/take/frames/cam01/000001.png"
"$bin" "${args[@]}" --out "$out" >/dev/null 2>&1
check "a changed frame redoes itself only" [ "$(reused "$out")" -eq 3 ]
check "and changes its mesh" bash -c "! cmp -s '$tmp/clean/meshes/000001.glb' '$out/meshes/000001.glb'"
check "not the others" cmp -s "$tmp/clean/meshes/000002.glb" "$out/meshes/000002.glb"

echo "resume_test: $passes passed, $failures failed"
[ "$failures" -eq 0 ]
