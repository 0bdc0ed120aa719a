#!/usr/bin/env bash
# SIGKILL at 20 random points of `studio4d run`, each run then started again
# with the same arguments: every restart ends with the outputs of an
# uninterrupted run byte for byte (as resume_test.sh compares them).
#  - 20 kills at a random atomic write (STUDIO4D_TEST_KILL_AT_WRITE=N: after
#    the temporary is written and synced, before the rename), N drawn from
#    every write of the run;
#  - 5 more at a random moment (a random delay from the start, up to the
#    clean run's own duration): mid-computation, mid-write, mid-fsync, which
#    the write hook cannot reach.
# The points come from KILL_TEST_SEED (default: the clock), printed first so
# that a failure can be replayed. Run by ctest as pipeline/kill_test with
# STUDIO4D set to the binary.
set -u
bin=${STUDIO4D:?set STUDIO4D to the studio4d binary}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
. "$(dirname "$0")/fault_test_lib.sh"
seed=${KILL_TEST_SEED:-$(date +%s)}
echo "kill_test: KILL_TEST_SEED=$seed"
RANDOM=$seed

"$bin" synth --out "$tmp/take" --preset tiny --frames 4 --calibration-frames 4 \
  --background-frames 2 --seed 5 >/dev/null 2>&1 || {
  echo "FAIL: synth" >&2
  exit 1
}
args=(run --capture "$tmp/take" --calib "$tmp/take/truth/calib.json" --voxel 0.03
  --save-masks --threads 2)
start=$(date +%s%N)
"$bin" "${args[@]}" --out "$tmp/clean" >/dev/null 2>&1
run_ms=$((($(date +%s%N) - start) / 1000000))
echo "kill_test: the clean run takes $run_ms ms"
check "clean run" [ -f "$tmp/clean/sequence.json" ]
# Every file is one atomic write, run.json two.
writes=$(($(find "$tmp/clean" -type f | wc -l) + 1))

for i in $(seq 1 20); do
  n=$((1 + RANDOM % writes))
  out=$tmp/write$i
  # (in a subshell: bash would report each kill on stderr, the run is meant to die)
  code=$(
    STUDIO4D_TEST_KILL_AT_WRITE=$n "$bin" "${args[@]}" --out "$out" >/dev/null 2>&1
    echo $?
  )
  check "kill $i at write $n of $writes (exit $code)" [ "$code" -eq 137 ]
  "$bin" "${args[@]}" --out "$out" >/dev/null 2>&1
  check "kill $i at write $n: resumed to the same outputs" same_outputs "$tmp/clean" "$out"
  rm -rf "$out"
done

for i in $(seq 1 5); do
  delay_ms=$((RANDOM % (run_ms + 1)))
  out=$tmp/time$i
  "$bin" "${args[@]}" --out "$out" >/dev/null 2>&1 &
  pid=$!
  sleep "$(printf '%d.%03d' $((delay_ms / 1000)) $((delay_ms % 1000)))"
  kill -KILL "$pid" 2>/dev/null
  wait "$pid" 2>/dev/null
  "$bin" "${args[@]}" --out "$out" >/dev/null 2>&1
  check "kill after $delay_ms ms: resumed to the same outputs" same_outputs "$tmp/clean" "$out"
  rm -rf "$out"
done

echo "kill_test: $passes passed, $failures failed"
[ "$failures" -eq 0 ]
