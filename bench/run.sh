#!/usr/bin/env bash
# Runs every Google Benchmark program in BUILD/bench (default build/), one core
# each (the targets are single-core figures), and prints their tables.
# Usage: bench/run.sh [BUILD_DIR] [extra benchmark flags...]
set -euo pipefail
build=${1:-build}
shift || true
status=0
for b in "$build"/bench/*; do
  [ -x "$b" ] || continue
  echo "== $(basename "$b")"
  taskset -c 0 "$b" --benchmark_counters_tabular=true "$@" || status=1
done
exit $status
