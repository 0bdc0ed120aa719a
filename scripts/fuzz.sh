#!/usr/bin/env bash
# Runs every libFuzzer target of BUILD_DIR/fuzz for SECONDS each, starting
# from the committed seed corpus (fuzz/corpus/<target>, left as it is: new
# inputs go to a scratch copy). A crash fails the run and names the input to
# keep as fuzz/regressions/<target>/ (ctest replays those).
#   scripts/fuzz.sh BUILD_DIR SECONDS
set -euo pipefail
build=${1:?build folder}
seconds=${2:-30}
root=$(cd "$(dirname "$0")/.." && pwd)
scratch=$(mktemp -d)
trap 'rm -rf "$scratch"' EXIT
artifacts="$build/fuzz-artifacts"
mkdir -p "$artifacts"
failed=0
for bin in "$build"/fuzz/*_fuzz; do
  name=$(basename "$bin")
  mkdir -p "$scratch/$name"
  # UBSan reports count as crashes; leaks too.
  if ! UBSAN_OPTIONS=halt_on_error=1:print_stacktrace=1 ASAN_OPTIONS=detect_leaks=1 \
      nice -n 15 "$bin" -max_total_time="$seconds" -timeout=20 -rss_limit_mb=2560 \
      -max_len=65536 -print_final_stats=1 -artifact_prefix="$artifacts/$name-" \
      "$scratch/$name" "$root/fuzz/corpus/$name" >"$scratch/$name.log" 2>&1; then
    echo "fuzz: $name FAILED; the input is in $artifacts (keep it as fuzz/regressions/$name/)" >&2
    grep -E "ERROR|SUMMARY|terminate|what\(\)" "$scratch/$name.log" | head -5 >&2
    failed=1
  else
    runs=$(grep -o 'stat::number_of_executed_units: *[0-9]*' "$scratch/$name.log" | grep -o '[0-9]*$')
    echo "fuzz: $name ok ($runs inputs in ${seconds} s)"
  fi
done
exit $failed
