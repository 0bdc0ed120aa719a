# Helpers shared by the fault tests of `studio4d run` (disk_full_test.sh,
# kill_test.sh, faults_test.sh): sourced, not run. Expects $bin (the binary)
# and $tmp (a scratch folder) to be set.

failures=0
passes=0
export STUDIO4D_LOG_LEVEL=warn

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

# report.json without what differs between an interrupted and a whole run
# (timings, what was kept) or names the threads used.
stable_report() {
  sed -e '/"ms": {/,/}/d' -e '/"seconds":/d' -e '/"setup_seconds":/d' \
    -e '/"frames_seconds":/d' -e '/"frames_reused":/d' \
    -e '/"calibration_reused":/d' -e '/"threads":/d' "$1/report.json"
}

same_outputs() {  # same_outputs A B: every output equal, temporaries gone
  diff -r -x report.json -x report.html -x records "$1" "$2" >&2 &&
    diff <(ls "$1/records") <(ls "$2/records") >&2 &&
    diff <(stable_report "$1") <(stable_report "$2") >&2 &&
    [ -z "$(find "$2" -name '.*tmp*')" ]
}

# What a stopped run left is a part of the whole run: every mesh, mask and
# record name there is in CLEAN, and every mesh and mask is byte for byte
# CLEAN's (a record's timings differ, so records are only named).
intact_part_of() {  # intact_part_of CLEAN PARTIAL
  local f
  # A run that failed before its first output leaves no folder at all.
  [ -e "$2" ] || return 0
  [ -z "$(find "$2" -name '.*tmp*')" ] || {
    echo "  temporaries left in $2" >&2
    return 1
  }
  for f in $(cd "$2" && find meshes masks records -type f 2>/dev/null); do
    [ -e "$1/$f" ] || {
      echo "  $f is not an output of the whole run" >&2
      return 1
    }
    case $f in
    records/*) ;;
    *) cmp -s "$1/$f" "$2/$f" || {
      echo "  $f differs from the whole run's" >&2
      return 1
    } ;;
    esac
  done
  # A frame whose record says it has a mesh has it: the record is written
  # last.
  for f in $(cd "$2" && ls records 2>/dev/null); do
    grep -q '"empty":false' "$2/records/$f" && grep -q '"ok":true' "$2/records/$f" || continue
    [ -f "$2/meshes/${f%.json}.glb" ] || {
      echo "  frame ${f%.json} has a record but no mesh" >&2
      return 1
    }
  done
}

reused() {  # reused DIR: frames_reused of its report.json
  sed -n 's/^ *"frames_reused": \([0-9]*\),*$/\1/p' "$1/report.json"
}
