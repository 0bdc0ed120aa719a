#!/usr/bin/env bash
# End-to-end tests of the studio4d binary: help, version, one-line errors with
# a non-zero exit, and that a failed command leaves no output behind.
# Run by ctest as cli/cli_test with STUDIO4D set to the binary.
set -u
bin=${STUDIO4D:?set STUDIO4D to the studio4d binary}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
failures=0
passes=0

check() {  # check NAME CONDITION...
  local name=$1
  shift
  if "$@"; then
    passes=$((passes + 1))
  else
    echo "FAIL: $name" >&2
    failures=$((failures + 1))
  fi
}

one_line_error() {  # one_line_error EXPECTED_FRAGMENT COMMAND...: exit != 0, 1 line on stderr
  local fragment=$1
  shift
  "$@" >"$tmp/out" 2>"$tmp/err"
  local code=$?
  local lines
  lines=$(grep -c . "$tmp/err")
  if [ "$code" -eq 0 ] || [ "$lines" -ne 1 ] || ! grep -q -- "$fragment" "$tmp/err"; then
    echo "  exit=$code stderr:" >&2
    sed 's/^/    /' "$tmp/err" >&2
    return 1
  fi
}

one_error_after_progress() {  # the same, after our own log lines: exit != 0, one error
  local fragment=$1
  shift
  "$@" >"$tmp/out" 2>"$tmp/err"
  local code=$?
  local errors others
  errors=$(grep -c "error" "$tmp/err")
  others=$(grep -vc -e '^\[[0-9:.]*\] ' -e '^studio4d ' "$tmp/err")
  if [ "$code" -eq 0 ] || [ "$errors" -ne 1 ] || [ "$others" -ne 0 ] ||
    ! grep -q -- "$fragment" "$tmp/err"; then
    echo "  exit=$code stderr:" >&2
    sed 's/^/    /' "$tmp/err" >&2
    return 1
  fi
}

check "--version" bash -c "'$bin' --version | grep -q '^studio4d [0-9]'"

# `live` and `run` run themselves again with glibc's malloc heaps in
# transparent huge pages (main.cc), keeping the user's other tunables, unless
# told not to; not where the kernel has none or a sanitizer owns the
# allocator; the other commands never.
if ! grep -q '\[never\]' /sys/kernel/mm/transparent_hugepage/enabled 2>/dev/null &&
  ! ldd "$bin" | grep -q -E 'lib(a|t)san'; then
  huge_pages() { env -u GLIBC_TUNABLES "$@" STUDIO4D_LOG_LEVEL=debug "$bin" live --help 2>&1; }
  check "heaps in huge pages" bash -c "$(declare -f huge_pages); bin='$bin'; huge_pages |
    grep -q 'huge pages (GLIBC_TUNABLES=glibc.malloc.hugetlb=1)'"
  check "other tunables kept" bash -c "$(declare -f huge_pages); bin='$bin';
    huge_pages GLIBC_TUNABLES=glibc.malloc.trim_threshold=4294967296 |
    grep -q 'GLIBC_TUNABLES=glibc.malloc.trim_threshold=4294967296:glibc.malloc.hugetlb=1)'"
  check "huge pages opted out" bash -c "$(declare -f huge_pages); bin='$bin';
    ! huge_pages GLIBC_TUNABLES=glibc.malloc.hugetlb=0 | grep -q 'huge pages'"
  check "huge pages for run too" bash -c "env -u GLIBC_TUNABLES STUDIO4D_LOG_LEVEL=debug \
    '$bin' run --help 2>&1 | grep -q 'huge pages (GLIBC_TUNABLES=glibc.malloc.hugetlb=1)'"
  check "huge pages for live and run only" bash -c "! env -u GLIBC_TUNABLES \
    STUDIO4D_LOG_LEVEL=debug '$bin' reconstruct --help 2>&1 | grep -q 'huge pages'"
fi
check "--help lists commands" bash -c "'$bin' --help | grep -q import-calib"
check "no command is a usage error" bash -c "! '$bin' >/dev/null 2>&1"
check "unknown command" one_line_error "unknown command" "$bin" frobnicate
for cmd in $("$bin" --help | awk '/^commands:/{on=1; next} on && NF {print $1}'); do
  check "$cmd --help" bash -c "'$bin' $cmd --help | grep -qi usage"
done
check "import-calib without --out" one_line_error "--out" "$bin" import-calib --pmatrices x
check "import-calib missing file" one_line_error "file not found" \
  "$bin" import-calib --pmatrices "$tmp/none.txt" --size 720x576 --out "$tmp/calib.json"
check "import-calib bad size" one_line_error "--size" \
  "$bin" import-calib --pmatrices "$tmp/none.txt" --size 720 --out "$tmp/calib.json"
printf '2\na 1 0 0 0 0 1 0 0 0 0 1 5\nb 1 0 0\n' >"$tmp/bad.txt"
check "import-calib truncated list" one_line_error "'b'" \
  "$bin" import-calib --pmatrices "$tmp/bad.txt" --size 720x576 --out "$tmp/calib.json"
check "no calib.json after a failure" test ! -e "$tmp/calib.json"
printf 'hello\n1 2 3\n' >"$tmp/what.txt"
check "import-calib unknown format lists the formats" one_line_error "formats: calib-json" \
  "$bin" import-calib --in "$tmp/what.txt" --out "$tmp/calib.json"
check "import-calib unknown --format" one_line_error "opencv-stereo" \
  "$bin" import-calib --in "$tmp/what.txt" --format bundler --out "$tmp/calib.json"
printf '{"fps": 25, "cameras": [{"name": "cam00", "id": "127.0.0.2", "exposure": 5}]}' >"$tmp/RIG.json"
check "record: a bad RIG.json names the field" one_line_error "cameras\[0\]: unknown field 'exposure'" \
  "$bin" record --config "$tmp/RIG.json" --out "$tmp/take" --seconds 1
check "record: nothing written after a bad RIG.json" test ! -e "$tmp/take"
printf '{"cameras": [{"name": "cam00", "id": "x", "pixel_format": "Bayer8"}]}' >"$tmp/RIG.json"
check "record: a bad pixel format names camera and field" one_line_error "cameras\[0\] (cam00).pixel_format: 'Bayer8'" \
  "$bin" record --config "$tmp/RIG.json" --out "$tmp/take" --seconds 1
check "extract: not a recording" one_line_error "no recording.json" \
  "$bin" extract --raw "$tmp" --out "$tmp/cap"
check "extract: nothing written after a failure" test ! -e "$tmp/cap"
check "led-schedule: missing calib.json" one_line_error "file not found" \
  "$bin" led-schedule --calib "$tmp/none.json" --out "$tmp/leds"
check "make-capture without images" one_line_error "images folder not found" \
  "$bin" make-capture --images "$tmp/none" --calib "$tmp/none.json" --out "$tmp/mc"
check "a bad option is one line without a source line" one_line_error "chroma.ratio" \
  "$bin" segment --capture "$tmp/none" --method chroma --key-ratio 0.5 --out "$tmp/seg"
check "and no source line in it" bash -c "! grep -q '\.cc:' '$tmp/err'"
check "segment unknown method names the new ones" one_line_error "dark" \
  "$bin" segment --capture "$tmp/none" --method greenscreen --out "$tmp/seg"

# synth: bad options are one line and leave nothing behind.
check "synth unknown preset" one_line_error "unknown preset 'huge'" \
  "$bin" synth --out "$tmp/cap" --preset huge
check "synth zero frames" one_line_error "--frames must be at least 1" \
  "$bin" synth --out "$tmp/cap" --frames 0
mkdir -p "$tmp/mine" && echo keep >"$tmp/mine/notes.txt"
check "synth refuses a folder that is not a capture" one_line_error "not a capture folder" \
  "$bin" synth --out "$tmp/mine" --preset tiny --frames 1
check "synth left the folder alone" grep -q keep "$tmp/mine/notes.txt"
check "synth left no capture behind" test ! -e "$tmp/cap"
check "synth left no partial folder" bash -c "! ls -a '$tmp' | grep -q partial"
check "synth tiny capture" bash -c "'$bin' synth --out '$tmp/cap' --preset tiny --frames 1 \
  --calibration-frames 2 --background-frames 1 2>/dev/null"
check "synth wrote capture.json" test -f "$tmp/cap/capture.json"
check "synth over an existing capture" bash -c "'$bin' synth --out '$tmp/cap' --preset tiny \
  --frames 1 --calibration-frames 2 --background-frames 1 2>/dev/null"

# Bad numbers in options are one-line user errors, never an internal error or
# a source line: every numeric option of every command, with values a user
# might type by mistake. Paths are missing so that nothing runs past the
# option checks.
no_source_line() {  # no_source_line COMMAND...: any exit, stderr free of internal errors
  timeout 30 "$@" >"$tmp/out" 2>"$tmp/err"
  if grep -qE '\.(cc|h):[0-9]|internal error|please report' "$tmp/err" ||
    [ "$(grep -c . "$tmp/err")" -gt 1 ]; then
    sed 's/^/    /' "$tmp/err" | head -3 >&2
    return 1
  fi
}
declare -A audit_paths=([--out]="$tmp/audit" [--capture]="$tmp/none" [--calib]="$tmp/none.json"
  [--masks]="$tmp/none" [--meshes]="$tmp/none" [--result]="$tmp/none" [--mesh]="$tmp/none.ply"
  [--camera]=x [--images]="$tmp/none" [--scene]="$tmp/none.json")
for cmd in $("$bin" --help | awk '/^commands:/{on=1; next} on && NF {print $1}'); do
  help=$("$bin" $cmd --help)
  args=()
  for flag in "${!audit_paths[@]}"; do
    grep -qE "^ +$flag " <<<"$help" && args+=("$flag=${audit_paths[$flag]}")
  done
  [ "$cmd" = view ] && args+=("$tmp/none")
  for opt in $(grep -oE '^ +--[a-z0-9-]+ (INT|FLOAT|UINT)' <<<"$help" | awk '{print $1}'); do
    for value in -4 nan 1e999; do
      check "$cmd $opt=$value" no_source_line "$bin" $cmd "${args[@]}" "$opt=$value"
    done
  done
done
check "the audit wrote nothing" test ! -e "$tmp/audit"
check "synth --noise nan" one_line_error "--noise must be in" \
  "$bin" synth --out "$tmp/cap2" --noise nan
check "synth --seed -1" one_line_error "--seed must be >= 0" "$bin" synth --out "$tmp/cap2" --seed -1
check "demo --seed -1" one_line_error "--seed must be >= 0" "$bin" demo --out "$tmp/demo" --seed -1
check "calibrate --threads -4" one_line_error "--threads must be >= 0" \
  "$bin" calibrate --capture "$tmp/none" --out "$tmp/c.json" --threads -4
check "calibrate with one camera twice" one_line_error "--camera a is given twice" \
  "$bin" calibrate --board 9x6 --square 0.02 --camera "a=$tmp/x*.png" \
  --camera "a=$tmp/y*.png" --out "$tmp/c.json"
for size in 720x576junk 99999999x99999999 0x576; do
  check "import-calib --size $size" one_line_error "--size must be WxH" \
    "$bin" import-calib --pmatrices "$tmp/bad.txt" --size "$size" --out "$tmp/calib.json"
done
check "demo refuses a folder that is not its own" one_line_error "not a demo's folder" \
  "$bin" demo --out "$tmp/mine" --preset tiny --frames 1
check "demo left the folder alone" grep -q keep "$tmp/mine/notes.txt"

# view and render: user errors are one line.
check "view missing folder" one_line_error "result folder" "$bin" view "$tmp/none"
check "render bad image type" one_line_error "--out" \
  "$bin" render --mesh "$tmp/m.glb" --calib "$tmp/c.json" --camera cam00 --out "$tmp/x.tif"
check "render missing calib" one_line_error "$tmp/none.json" \
  "$bin" render --mesh "$tmp/m.glb" --calib "$tmp/none.json" --camera cam00 --out "$tmp/x.png"
check "render wrote nothing" test ! -e "$tmp/x.png"

dino=${SHARED_DIR:-}/data/oxford_dino/dino_Ps.txt
if [ -f "$dino" ]; then
  check "import-calib dino" "$bin" import-calib --pmatrices "$dino" --size 720x576 \
    --out "$tmp/dino.json" 2>/dev/null
  check "dino calib.json has 36 cameras" bash -c "grep -c '\"name\"' '$tmp/dino.json' | grep -qx 36"
fi

temple=${SHARED_DIR:-}/data/middlebury_temple
if [ -f "$temple/templeSR_par.txt" ]; then
  # The worked example of docs/real-data.md, command by command.
  check "import-calib temple (format sniffed)" bash -c "'$bin' import-calib \
    --in '$temple/templeSR_par.txt' --out '$tmp/temple.json' 2>/dev/null"
  check "make-capture temple" bash -c "'$bin' make-capture --images '$temple' \
    --calib '$tmp/temple.json' --out '$tmp/temple' 2>/dev/null"
  check "temple capture has no background" test ! -e "$tmp/temple/background"
  check "segment temple without background plates" bash -c "'$bin' segment \
    --capture '$tmp/temple' --method dark --out '$tmp/tout' 2>/dev/null"
  rm -rf "$tmp/temple/frames"  # reconstruct needs only the masks
  check "reconstruct temple without frames/" bash -c "'$bin' reconstruct \
    --capture '$tmp/temple' --calib '$tmp/temple.json' --masks '$tmp/tout/masks' \
    --out '$tmp/tout' 2>/dev/null"
  check "temple mesh is watertight" bash -c "grep -q '\"non_watertight_frames\": 0' \
    '$tmp/tout/reconstruct.json' && test -s '$tmp/tout/meshes/000000.glb'"
  printf '2\nv1.png 1 0 0 0 1 0 0 0 1 1 0 0 0 1 0 0 0 1 0 0 1\nv2.png 1 0 0 0 1 0 0 0 1 1 0.1 0 0 1 0 0 0 1 0 0 1\n' \
    >"$tmp/bad_par.txt"
  check "a rotation far from orthogonal is one line naming the camera" \
    one_line_error "camera 'v2': R is not a rotation" \
    "$bin" import-calib --in "$tmp/bad_par.txt" --size 640x480 --out "$tmp/bad.json"
  check "and no source line in it" bash -c "! grep -q '\.cc:' '$tmp/err'"
fi

# reconstruct on the tiny capture: bad --out, view counts, masks a libpng
# decoder chokes on (its own stderr line must not appear), a run out of memory.
rec() { "$bin" reconstruct --capture "$tmp/cap" --calib "$tmp/cap/truth/calib.json" "$@"; }
check "reconstruct --out naming a file" one_line_error "not a folder" \
  rec --masks "$tmp/cap/truth/masks" --out "$tmp/mine/notes.txt"
check "reconstruct --min-views above the cameras" one_line_error "--min-views 9 is more than" \
  rec --masks "$tmp/cap/truth/masks" --out "$tmp/rec" --min-views 9
check "reconstruct --max-missing at the cameras" one_error_after_progress "--max-missing 5" \
  rec --masks "$tmp/cap/truth/masks" --out "$tmp/rec" --max-missing 5
check "and no result folder" test ! -e "$tmp/rec"
# The stage flags are declared once (cli/stage_flags.h) and range-checked by
# the options' Check(), in every command that takes them.
check "reconstruct --smooth -1 (the shared cleanup flags)" one_line_error \
  "--smooth must be in" rec --masks "$tmp/cap/truth/masks" --out "$tmp/rec" --smooth -1
check "run --k -1 (the shared segmentation flags)" one_line_error "k must be in (0, 1000]" \
  "$bin" run --capture "$tmp/cap" --out "$tmp/runout" --k -1
check "segment --key red" one_line_error "--key must be green or blue" \
  "$bin" segment --capture "$tmp/cap" --out "$tmp/segout" --key red
cp -r "$tmp/cap/truth/masks" "$tmp/badmasks"
python3 - "$tmp/badmasks/cam02/000000.png" <<'PY'
import sys
p = sys.argv[1]
b = bytearray(open(p, "rb").read())
i = b.index(b"IDAT") + 40
b[i] ^= 0x5A  # a CRC error inside the image data
open(p, "wb").write(bytes(b))
PY
check "reconstruct with a corrupt PNG mask: our one line only" one_error_after_progress \
  "cam02/000000.png: corrupt PNG" rec --masks "$tmp/badmasks" --out "$tmp/rec"
check "a failed reconstruct leaves no folder" test ! -e "$tmp/rec"
# Not under AddressSanitizer (STUDIO4D_SANITIZER, set by the asan test
# preset): its shadow memory needs terabytes of address space, which the
# ulimit that stands for a small machine here refuses.
if [ -z "${STUDIO4D_SANITIZER:-}" ]; then
  check "reconstruct out of memory is refused with the figure" bash -c "ulimit -v 1500000; \
    '$bin' reconstruct --capture '$tmp/cap' --calib '$tmp/cap/truth/calib.json' \
    --masks '$tmp/cap/truth/masks' --out '$tmp/rec' --voxel 0.0012 --threads 1 2>&1 | \
    grep -q 'needs about .* but only .* is available'"
  check "and leaves no folder" test ! -e "$tmp/rec"
fi

# run, texture, eval: one-line errors, and the one-command run on the tiny
# capture written above (its truth calibration given).
check "run without a capture" one_line_error "capture folder not found" \
  "$bin" run --capture "$tmp/none" --out "$tmp/runout"
check "run with a bad texture mode" one_line_error "--texture must be atlas, vertex or off" \
  "$bin" run --capture "$tmp/cap" --out "$tmp/runout" --texture glossy
check "run --out naming a file" one_line_error "not a folder" \
  "$bin" run --capture "$tmp/cap" --calib "$tmp/cap/truth/calib.json" --out "$tmp/mine/notes.txt"
check "texture without meshes" one_line_error "mesh folder not found" \
  "$bin" texture --capture "$tmp/cap" --calib "$tmp/cap/truth/calib.json" \
  --meshes "$tmp/none" --out "$tmp/texout"
check "eval of a folder without meshes" one_line_error "no meshes" \
  "$bin" eval --capture "$tmp/cap" --result "$tmp/none"
check "run the tiny capture" bash -c "'$bin' run --capture '$tmp/cap' \
  --calib '$tmp/cap/truth/calib.json' --out '$tmp/runout' --voxel 0.02 >/dev/null 2>&1"
check "run wrote the sequence" bash -c "test -s '$tmp/runout/meshes/000000.glb' && \
  grep -q studio4d-sequence '$tmp/runout/sequence.json' && test -s '$tmp/runout/report.html'"
check "eval scores it" bash -c "'$bin' eval --capture '$tmp/cap' --result '$tmp/runout' \
  --json 2>/dev/null | grep -q psnr_db"

# live: a replay of the tiny capture, its report, and its mistakes.
live() { "$bin" live --capture "$tmp/cap" --calib "$tmp/cap/truth/calib.json" --voxel 0.02 "$@"; }
check "live --texture atlas is refused" one_line_error "not a live mode" live --texture atlas
check "live --report into a missing folder" one_line_error "--report" \
  live --report "$tmp/none/live.json"
check "live --in-flight 0" one_line_error "--in-flight" live --in-flight 0
check "live replays the take and reports" bash -c "'$bin' live --capture '$tmp/cap' \
  --calib '$tmp/cap/truth/calib.json' --voxel 0.02 --paced 20 --report '$tmp/live.json' \
  >'$tmp/live.out' 2>&1 && grep -q '\"frames_done\"' '$tmp/live.json' && \
  grep -q 'fps achieved' '$tmp/live.out'"
# A Bayer take is replayed as its raw mosaics, each quad a half-size pixel.
check "live replays a Bayer take raw" bash -c "'$bin' synth --out '$tmp/bayercap' \
  --preset tiny --frames 2 --calibration-frames 4 --background-frames 2 --format bayer \
  >/dev/null 2>&1 && STUDIO4D_LOG_LEVEL=info '$bin' live --capture '$tmp/bayercap' \
  --calib '$tmp/bayercap/truth/calib.json' --voxel 0.02 --paced 20 \
  --report '$tmp/live_bayer.json' >'$tmp/live_bayer.out' 2>&1 && \
  grep -q 'raw Bayer mosaics' '$tmp/live_bayer.out' && \
  grep -q '\"frames_done\": 2' '$tmp/live_bayer.json'"

echo "cli_test: $passes passed, $failures failed"
[ "$failures" -eq 0 ]
