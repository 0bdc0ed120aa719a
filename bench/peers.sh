#!/usr/bin/env bash
# Peers side by side: our segmentation, visual hull and marching cubes against
# OpenCV's MOG2, Open3D's silhouette carving and VTK's flying edges / marching
# cubes, on the same inputs in one run, one core each; prints the table of
# docs/BENCHMARKS.md "Peers side by side" (peer time / our time, quality).
# Needs the bench packages (scripts/install-bench-deps.sh) and BUILD/bin/peers_bench.
# Usage: bench/peers.sh [BUILD_DIR] [WORK_DIR]   (WORK_DIR default: a temporary one)
set -euo pipefail
build=${1:-build}
work=${2:-}
if [ -z "$work" ]; then
  work=$(mktemp -d)
  trap 'rm -rf "$work"' EXIT
fi
here=$(cd "$(dirname "$0")" && pwd)
# Debian's python3, which the python3-open3d and python3-vtk9 packages are
# for (a pyenv or venv python3 first on the PATH would not see them).
py=/usr/bin/python3
bench=$build/bin/peers_bench
[ -x "$bench" ] || { echo "peers.sh: $bench not built (cmake --build $build --target peers_bench)" >&2; exit 1; }

echo "peers.sh: $(date -u '+%F %H:%M UTC'), load:$(uptime | sed 's/.*load average://')" >&2
# Renders the studio on all cores, times our side pinned to CPU 0.
"$bench" inputs "$work"
# The peers on the same core, one thread each.
OMP_NUM_THREADS=1 taskset -c 0 "$py" "$here/peers/open3d_hull.py" "$work" "${PEERS_O3D_RUNS:-3}"
OMP_NUM_THREADS=1 taskset -c 0 "$py" "$here/peers/vtk_mc.py" "$work" "${PEERS_VTK_RUNS:-7}"
"$bench" report "$work"
echo "peers.sh: done $(date -u '+%H:%M UTC'), load:$(uptime | sed 's/.*load average://')" >&2
