#!/usr/bin/env bash
# Installs every Debian 12 package studio4d needs to build, test and run.
# Idempotent and non-interactive; returns at once when everything is present.
set -euo pipefail

packages=(
  build-essential cmake ninja-build pkg-config ccache clang-format
  libopencv-dev libeigen3-dev libceres-dev libtbb-dev
  libspdlog-dev libfmt-dev nlohmann-json3-dev libcli11-dev
  libtinygltf-dev libstb-dev libmeshoptimizer-dev
  libpng-dev  # core/file_io.cc decodes PNGs with its own error handler
  libisal-dev  # core/png_decode.cc: the PNG fast path's inflate (ISA-L)
  libmaxflow-dev  # Boykov-Kolmogorov max-flow: texture view selection
  libgtest-dev libgmock-dev libbenchmark-dev
  libcpp-httplib-dev  # `studio4d view`: the viewer's HTTP server
  nodejs chromium     # viewer/: bundling (npm ci, esbuild) and the headless browser tests
  opencv-doc  # OpenCV's sample chessboard photos: calib/real_images_test
  # Acquisition: GigE Vision cameras through Aravis (libusb and zlib headers
  # are what aravis-0.8.pc requires of pkg-config); the camera simulator
  # (aravis-tools), arv-tool (aravis-tools-cli) and network namespaces
  # (iproute2) for acquire/gige_test.
  libaravis-dev libusb-1.0-0-dev zlib1g-dev aravis-tools aravis-tools-cli iproute2
)

missing=()
for p in "${packages[@]}"; do
  # dpkg-query prints "install ok installed" only for a fully installed package.
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q '^install ok installed$'; then
    missing+=("$p")
  fi
done

# npm comes inside NodeSource's nodejs but is a separate package in Debian's;
# ask for Debian's npm only when none is on the PATH (the two would conflict).
if ! command -v npm >/dev/null 2>&1; then
  missing+=(npm)
fi

if [ ${#missing[@]} -eq 0 ]; then
  exit 0
fi

echo "install-deps: installing ${missing[*]}" >&2
SUDO=""
if [ "$(id -u)" -ne 0 ]; then
  if command -v sudo >/dev/null 2>&1; then
    SUDO="sudo"
  else
    echo "install-deps: missing packages (${missing[*]}) and not root; run this script as root" >&2
    exit 1
  fi
fi
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
echo "install-deps: done" >&2
