#!/usr/bin/env bash
# Makes TAKE, a capture of FRAMES frames from the rendered frames of CAPTURE
# looped (frame i is rendered frame i mod RENDERED, as symlinks: rendering
# hundreds of studio-preset frames takes longer than running them), with the
# capture's own capture.json, background, calibration and truth.
#   bench/loop_take.sh CAPTURE FRAMES TAKE
set -euo pipefail
capture=$(cd "${1:?capture folder}" && pwd)
frames=${2:?number of frames}
take=${3:?take folder}
rm -rf "$take"
mkdir -p "$take/frames"
for f in capture.json background calibration truth; do
  [ -e "$capture/$f" ] && ln -s "$capture/$f" "$take/$f"
done
for camera_dir in "$capture/frames"/*/; do
  camera=$(basename "$camera_dir")
  mapfile -t rendered < <(cd "$camera_dir" && ls)
  mkdir -p "$take/frames/$camera"
  for ((i = 0; i < frames; i++)); do
    ln -s "$camera_dir${rendered[i % ${#rendered[@]}]}" \
      "$take/frames/$camera/$(printf '%06d' "$i").${rendered[0]##*.}"
  done
done
