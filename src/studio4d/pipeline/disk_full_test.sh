#!/usr/bin/env bash
# The disk fills up while `studio4d run` writes its results: on a small
# tmpfs, filled to leave just the room of the files before a given one, the
# run stops at that file with one line naming it and saying the disk is full
# (exit 1); what it wrote before is intact (each mesh and mask byte for byte
# the whole run's, no temporaries, no record without its mesh); once the
# space is freed the same command resumes and ends with the whole run's
# outputs, keeping the frames finished before. It stops at calib.json,
# run.json, a mesh, a mask, a record, sequence.json and report.html in turn.
#
# The tmpfs is mounted in a private mount namespace (unshare -rm: works
# without root where user namespaces are allowed), else directly as root;
# with neither the test is skipped (exit 77). A real file system's ENOSPC,
# not a simulated one, so every write path meets it as in a studio.
# Run by ctest as pipeline/disk_full_test with STUDIO4D set to the binary.
set -u
bin=${STUDIO4D:?set STUDIO4D to the studio4d binary}

if [ -z "${STUDIO4D_DISK_FULL_NS:-}" ]; then
  if unshare -rm true 2>/dev/null; then
    STUDIO4D_DISK_FULL_NS=1 exec unshare -rm bash "$0" "$@"
  fi
  if [ "$(id -u)" -ne 0 ]; then
    echo "disk_full_test: skipped: neither a user namespace nor root to mount a tmpfs" >&2
    exit 77
  fi
fi

tmp=$(mktemp -d)
disk=$tmp/disk
mkdir -p "$disk"
cleanup() {
  umount "$disk" 2>/dev/null
  rm -rf "$tmp"
}
trap cleanup EXIT
if ! mount -t tmpfs -o size=8m tmpfs "$disk" 2>/dev/null; then
  echo "disk_full_test: skipped: cannot mount a tmpfs here" >&2
  exit 77
fi
. "$(dirname "$0")/fault_test_lib.sh"

"$bin" synth --out "$tmp/take" --preset tiny --frames 4 --calibration-frames 4 \
  --background-frames 2 --seed 3 >/dev/null 2>&1 || {
  echo "FAIL: synth" >&2
  exit 1
}
args=(run --capture "$tmp/take" --calib "$tmp/take/truth/calib.json" --voxel 0.03
  --save-masks --threads 2)
"$bin" "${args[@]}" --out "$tmp/clean" >/dev/null 2>&1
check "clean run" [ -f "$tmp/clean/sequence.json" ]
need_kb=$(du -sk "$tmp/clean" | cut -f1)

says_disk_full() {  # says_disk_full FILE STDERR: the line names FILE
  grep -qF "studio4d run: error: $1: cannot write: the disk is full; free some space and run again" "$2" || {
    sed 's/^/    /' "$2" >&2
    return 1
  }
}

avail_kb() { df -k --output=avail "$disk" | tail -1 | tr -d ' '; }
pages_kb() { echo $((($(stat -c %s "$1") + 4095) / 4096 * 4)); }  # tmpfs counts pages

# The run's files in the order it writes them; the room before a file is
# what the files before it take, so a disk with exactly that much room stops
# the run at that file.
order=(calib.json run.json)
for frame in $(cd "$tmp/clean/meshes" && ls | sed 's/\.glb$//'); do
  order+=("meshes/$frame.glb")
  for camera in $(ls "$tmp/clean/masks"); do order+=("masks/$camera/$frame.png"); done
  order+=("records/$frame.json")
done
order+=(sequence.json report.json report.html)
room_before() {  # room_before FILE: KiB the files written before FILE take
  local f total=0
  for f in "${order[@]}"; do
    [ "$f" = "$1" ] && break
    total=$((total + $(pages_kb "$tmp/clean/$f")))
  done
  echo $total
}

kept_total=0
for target in calib.json run.json meshes/000001.glb masks/cam02/000002.png \
  records/000003.json sequence.json report.html; do
  out=$disk/out
  rm -rf "$out" "$disk/filler"
  fallocate -l $((($(avail_kb) - $(room_before "$target")) * 1024)) "$disk/filler"
  "$bin" "${args[@]}" --out "$out" >"$tmp/stdout" 2>"$tmp/stderr"
  code=$?
  at="disk full at $target"
  check "$at: the run fails (exit $code)" [ "$code" -eq 1 ]
  check "$at: in one line" [ "$(grep -c . "$tmp/stderr")" -eq 1 ]
  check "$at: saying the disk is full there" says_disk_full "$out/$target" "$tmp/stderr"
  check "$at: what was written is intact" intact_part_of "$tmp/clean" "$out"
  rm -f "$disk/filler"
  "$bin" "${args[@]}" --out "$out" >/dev/null 2>&1
  check "$at: resumed once space is freed" same_outputs "$tmp/clean" "$out"
  kept_total=$((kept_total + $(reused "$out")))
done
check "frames finished before the disk filled are kept ($kept_total)" [ "$kept_total" -ge 3 ]

echo "disk_full_test: $passes passed, $failures failed"
[ "$failures" -eq 0 ]
