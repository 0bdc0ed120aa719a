#!/usr/bin/env bash
# Installs the Debian 12 packages that only `make bench` needs: the peers that
# bench/peers.sh measures ours against (Open3D's visual hull, VTK's marching
# cubes, both from Python). Never needed to build, test or run studio4d.
# Idempotent and non-interactive like install-deps.sh; returns at once when
# everything is present.
set -euo pipefail

packages=(
  python3 python3-numpy
  python3-open3d  # VoxelGrid.carve_silhouette: the visual-hull peer
  python3-vtk9    # vtkFlyingEdges3D, vtkMarchingCubes: the marching-cubes peers
)

missing=()
for p in "${packages[@]}"; do
  # dpkg-query prints "install ok installed" only for a fully installed package.
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q '^install ok installed$'; then
    missing+=("$p")
  fi
done

if [ ${#missing[@]} -eq 0 ]; then
  exit 0
fi

echo "install-bench-deps: installing ${missing[*]}" >&2
SUDO=""
if [ "$(id -u)" -ne 0 ]; then
  if command -v sudo >/dev/null 2>&1; then
    SUDO="sudo"
  else
    echo "install-bench-deps: missing packages (${missing[*]}) and not root; run this script as root" >&2
    exit 1
  fi
fi
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
echo "install-bench-deps: done" >&2
