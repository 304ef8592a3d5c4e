#!/usr/bin/env bash
# Interruption and resumption of the MVS pipeline (CTest pipeline/resume_test).
#
#   resume_test.sh IGEV_SYNTH IGEV_MVS IGEV_RESUME_CHECK
#
# Renders the synthetic demo scene at a small size, runs `igev_mvs depth` (fixture weights, tiny
# working size, 1 GRU iteration, 1 thread) and `igev_mvs fuse` once without interruption (the
# reference), then for each scenario starts a fresh output folder, kills the pipeline with SIGKILL at
# one point, checks that every file left under a final name parses (partial files may only exist as
# "*.tmp.*"), reruns to completion and checks that no temporary file remains, every file parses, and
# the outputs equal the reference: data files (PFM, PNG, COLMAP .bin, PLY, cam/pair .txt) byte for
# byte, JSON summaries once their timing / per-view status fields are removed (igev_resume_check).
# Scenarios:
#   depth       SIGKILL once the first view's depth map exists (during depth estimation)
#   depth_tmp   SIGKILL as soon as a "*.tmp.*" file is seen (while an output is being written),
#               repeated over the run (each rerun is killed again at the next write it is caught in)
#   fuse        SIGKILL once fusion has started its passes over the depth maps (during fusion)
#   fuse_ply    SIGKILL while fused.ply is being written (its temporary exists)
# Exit status: 0 pass, 1 failure, 77 skipped (no ../shared fixtures; an error with IGEV_REQUIRE_SHARED=1).
set -uo pipefail
SYNTH=$1
MVS=$2
CHECK=$3
NAME=resume
# shellcheck source=tests/pipeline_test_lib.sh
. "$(dirname "$0")/../pipeline_test_lib.sh"

depth() { "$MVS" "${DEPTH_ARGS[@]}" --out "$1"; }
fuse() { "$MVS" "${FUSE_ARGS[@]}" --out "$1"; }

start=$(date +%s)
depth "$WORK/ref" >"$WORK/ref_depth.log" 2>&1 || { cat "$WORK/ref_depth.log"; echo "FAIL: reference depth run"; exit 1; }
fuse "$WORK/ref" >"$WORK/ref_fuse.log" 2>&1 || { cat "$WORK/ref_fuse.log"; echo "FAIL: reference fusion run"; exit 1; }
echo "reference run: $(( $(date +%s) - start )) s"
"$CHECK" parse "$WORK/ref" --no-tmp || fail "reference outputs do not parse"
num_depth=$(ls "$WORK/ref"/depth_maps/*.pfm | wc -l)
[ "$num_depth" -ge 2 ] || { echo "FAIL: the reference wrote $num_depth depth maps"; exit 1; }

# Starts the program "$@" in the background (an external command, so that $! is its own pid), waits until `probe` succeeds (checked as fast as bash can), then
# SIGKILLs it. Sets KILLED=1 if the kill happened while the process was still running.
run_and_kill() {
  local probe=$1
  shift
  KLOG=$WORK/killed_$((++RUNS)).log
  IGEV_LOG_LEVEL=info "$@" >"$KLOG" 2>&1 &
  local pid=$!
  CUR_PID=$pid
  KILLED=0
  while kill -0 "$pid" 2>/dev/null; do
    if $probe; then
      kill -9 "$pid" 2>/dev/null && KILLED=1
      break
    fi
  done
  wait "$pid" 2>/dev/null
  return 0
}

OUT=""
CUR_PID=0
RUNS=0
KLOG=/dev/null
# Temporary names are <stem>.tmp.<pid>.<n><ext> (io/base/file_util.cc): only this run's count.
# A depth map under its final name ("*.pfm" alone would also match a temporary "*.tmp.<pid>.<n>.pfm").
final_depth_maps() { local f; for f in "$OUT"/depth_maps/*.pfm; do [[ $f == *.tmp.* ]] || echo "$f"; done; }
have_depth() { [ -n "$(final_depth_maps)" ]; }
have_tmp() { local f=("$OUT"/**/*.tmp."$CUR_PID".*); [ ${#f[@]} -ge 1 ]; }
# A view output being written (not pair.txt, which every run writes first).
have_view_tmp() { local f=("$OUT"/*/**/*.tmp."$CUR_PID".*); [ ${#f[@]} -ge 1 ]; }
# Fusion has started its passes over the depth maps (its progress lines, at info level).
in_fusion() { [ -f "$KLOG" ] || return 1; local log; log=$(<"$KLOG"); [[ $log == *"fusion (search pass)"* || $log == *"fusion 1/"* ]]; }
have_ply_tmp() { local f=("$OUT"/fused.tmp."$CUR_PID".*); [ ${#f[@]} -ge 1 ]; }

after_kill() {  # scenario, what
  local tmps=("$OUT"/**/*.tmp.*)
  echo "  $1: killed $2 (${#tmps[@]} temporary files left: ${tmps[*]##*/})"
  "$CHECK" parse "$OUT" >"$WORK/check.log" || { cat "$WORK/check.log"; fail "$1: a final file is partial after SIGKILL"; }
}

finish_and_compare() {  # scenario
  depth "$OUT" >"$WORK/rerun.log" 2>&1 || { cat "$WORK/rerun.log"; fail "$1: depth rerun failed"; return; }
  fuse "$OUT" >>"$WORK/rerun.log" 2>&1 || { cat "$WORK/rerun.log"; fail "$1: fusion rerun failed"; return; }
  "$CHECK" parse "$OUT" --no-tmp || fail "$1: outputs after the rerun"
  "$CHECK" compare "$WORK/ref" "$OUT" || fail "$1: outputs differ from the uninterrupted run"
}

# 1. During depth estimation.
OUT=$WORK/s_depth
run_and_kill have_depth "$MVS" "${DEPTH_ARGS[@]}" --out "$OUT"
if [ "$KILLED" = 1 ]; then
  done_views=$(final_depth_maps | wc -l)
  after_kill depth "after $done_views of $num_depth depth maps"
  finish_and_compare depth
else
  fail "depth: the run finished before it could be killed"
fi

# 2. While a file is being written (retried: each rerun is killed at the next temporary it is seen in).
OUT=$WORK/s_tmp
caught=0
for attempt in 1 2 3 4 5 6; do
  probe=have_view_tmp
  [ "$attempt" = 1 ] && probe=have_tmp
  run_and_kill $probe "$MVS" "${DEPTH_ARGS[@]}" --out "$OUT"
  if [ "$KILLED" = 1 ]; then
    caught=$((caught + 1))
    after_kill depth_tmp "while writing (attempt $attempt)"
  else
    break
  fi
done
[ "$caught" -ge 1 ] || echo "  depth_tmp: no write was caught in progress (writes too fast to observe)"
finish_and_compare depth_tmp

# 3. During fusion (depth complete).
OUT=$WORK/s_fuse
depth "$OUT" >"$WORK/s_fuse_depth.log" 2>&1 || fail "fuse: depth run failed"
run_and_kill in_fusion "$MVS" "${FUSE_ARGS[@]}" --out "$OUT"
if [ "$KILLED" = 1 ]; then after_kill fuse "during its passes over the depth maps"; else echo "  fuse: fusion finished before the kill"; fi
finish_and_compare fuse

# 4. While fused.ply is being written.
OUT=$WORK/s_ply
depth "$OUT" >"$WORK/s_ply_depth.log" 2>&1 || fail "fuse_ply: depth run failed"
run_and_kill have_ply_tmp "$MVS" "${FUSE_ARGS[@]}" --out "$OUT"
if [ "$KILLED" = 1 ]; then after_kill fuse_ply "while fused.ply was written"; else echo "  fuse_ply: not caught while writing"; fi
finish_and_compare fuse_ply

echo "resume test: $failures failures, $(( $(date +%s) - start )) s"
[ "$failures" -eq 0 ]
