#!/usr/bin/env bash
# Depth estimation and fusion on the ranks of an MPI job (CTest cluster/mpirun_test).
#
#   mpirun_test.sh MPIRUN IGEV_SYNTH IGEV_MVS IGEV_RESUME_CHECK
#
# Renders the synthetic demo scene at a small size and runs `igev_mvs depth` (fixture weights, tiny
# working size, 1 GRU iteration, 1 thread per process) and `igev_mvs fuse` in one process: the
# reference. Then, on this machine (--oversubscribe: more ranks than cores is fine here):
#   ranks2      mpirun -n 2 depth + mpirun -n 2 fuse: every output equals the reference, data files
#               byte for byte, JSON without timing/status fields and the fusion's cache statistics
#               (each rank loads the depth maps its views need, so the loads add up differently)
#   ranks3      mpirun -n 3 depth (8 views over 3 ranks) + one-process fuse: the same
#   kill        SIGKILL one rank once a depth map exists: mpirun ends the job, every file under a
#               final name parses; mpirun -n 2 depth + fuse again finish the views and equal the
#               reference, with no temporary or per-rank summary left
#   bad view    a truncated depth map: fusion on 2 ranks skips it as one process does, same outputs
# Open MPI refuses to start as root unless told; CI runs as root, so the two variables are set.
# Exit status: 0 pass, 1 failure, 77 skipped (no ../shared fixtures; an error with IGEV_REQUIRE_SHARED=1).
set -uo pipefail
MPIRUN=$1
SYNTH=$2
MVS=$3
CHECK=$4
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
NAME=mpirun
# shellcheck source=tests/pipeline_test_lib.sh
. "$(dirname "$0")/../pipeline_test_lib.sh"
# --oversubscribe: this machine may have fewer cores than ranks; --bind-to none keeps a rank's
# threads free to move, as a plain run's are (the outputs do not depend on it: the thread count is fixed).
on_ranks() { local n=$1; shift; "$MPIRUN" -n "$n" --oversubscribe --bind-to none "$@"; }

start=$(date +%s)
"$MVS" "${DEPTH_ARGS[@]}" --out "$WORK/ref" >"$WORK/ref.log" 2>&1 &&
  "$MVS" "${FUSE_ARGS[@]}" --out "$WORK/ref" >>"$WORK/ref.log" 2>&1 ||
  { cat "$WORK/ref.log"; echo "FAIL: reference run"; exit 1; }
num_depth=$(ls "$WORK/ref"/depth_maps/*.pfm | wc -l)
[ "$num_depth" = 8 ] || { echo "FAIL: the reference wrote $num_depth depth maps, not 8"; exit 1; }
echo "reference run: $(( $(date +%s) - start )) s"

compare() {  # scenario, dir
  "$CHECK" parse "$2" --no-tmp || fail "$1: outputs do not parse or temporaries are left"
  local rank_files=("$2"/depth_summary.rank*.json)
  [ ${#rank_files[@]} = 0 ] || fail "$1: per-rank summaries left: ${rank_files[*]##*/}"
  "$CHECK" compare "$WORK/ref" "$2" --ignore cache || fail "$1: outputs differ from the one-process run"
}

# 1. Two ranks, depth and fusion.
OUT=$WORK/ranks2
if on_ranks 2 "$MVS" "${DEPTH_ARGS[@]}" --out "$OUT" >"$WORK/ranks2.log" 2>&1 &&
   on_ranks 2 "$MVS" "${FUSE_ARGS[@]}" --out "$OUT" >>"$WORK/ranks2.log" 2>&1; then
  compare ranks2 "$OUT"
else
  cat "$WORK/ranks2.log"; fail "ranks2: mpirun failed"
fi

# 2. Three ranks for depth (a split that is not even), fusion in one process.
OUT=$WORK/ranks3
if on_ranks 3 "$MVS" "${DEPTH_ARGS[@]}" --out "$OUT" >"$WORK/ranks3.log" 2>&1 &&
   "$MVS" "${FUSE_ARGS[@]}" --out "$OUT" >>"$WORK/ranks3.log" 2>&1; then
  compare ranks3 "$OUT"
else
  cat "$WORK/ranks3.log"; fail "ranks3: mpirun failed"
fi

# 3. A rank killed with SIGKILL during depth estimation, then a rerun on two ranks.
OUT=$WORK/kill
final_depth_maps() { local f; for f in "$OUT"/depth_maps/*.pfm; do [[ $f == *.tmp.* ]] || echo "$f"; done; }
IGEV_LOG_LEVEL=info on_ranks 2 "$MVS" "${DEPTH_ARGS[@]}" --out "$OUT" >"$WORK/kill.log" 2>&1 &
launcher=$!
killed=0
while kill -0 "$launcher" 2>/dev/null; do
  if [ -n "$(final_depth_maps)" ]; then
    # One of the ranks: an igev_mvs process writing into this folder.
    victim=$(pgrep -f -- "--out $OUT" | while read -r p; do
      [ "$(cat /proc/"$p"/comm 2>/dev/null)" = igev_mvs ] && echo "$p"; done | head -n 1)
    if [ -n "$victim" ] && kill -9 "$victim" 2>/dev/null; then killed=1; fi
    break
  fi
done
wait "$launcher"
launcher_rc=$?
if [ "$killed" = 1 ]; then
  done_views=$(final_depth_maps | wc -l)
  [ "$launcher_rc" != 0 ] || fail "kill: mpirun exited 0 after a rank was killed"
  echo "  kill: rank (pid $victim) killed after $done_views of $num_depth depth maps; mpirun exited $launcher_rc"
  "$CHECK" parse "$OUT" >"$WORK/check.log" || { cat "$WORK/check.log"; fail "kill: a final file is partial"; }
  if on_ranks 2 "$MVS" "${DEPTH_ARGS[@]}" --out "$OUT" >"$WORK/rerun.log" 2>&1 &&
     on_ranks 2 "$MVS" "${FUSE_ARGS[@]}" --out "$OUT" >>"$WORK/rerun.log" 2>&1; then
    compare kill "$OUT"
  else
    cat "$WORK/rerun.log"; fail "kill: the rerun failed"
  fi
else
  fail "kill: the job finished before a rank could be killed (rc $launcher_rc)"
fi

# 4. A damaged depth map: fusion on two ranks skips it as one process does (the rank that checks the
#    view tells the others), with the same cloud and summary.
if [ -d "$WORK/ranks2" ]; then
  for d in bad1 bad2; do
    cp -r "$WORK/ranks2" "$WORK/$d"
    rm -f "$WORK/$d"/fused.ply "$WORK/$d"/fusion_summary.json
    head -c 40 "$WORK/ranks2/depth_maps/00000003.pfm" >"$WORK/$d/depth_maps/00000003.pfm"
  done
  if "$MVS" "${FUSE_ARGS[@]}" --out "$WORK/bad1" >"$WORK/bad.log" 2>&1 &&
     on_ranks 2 "$MVS" "${FUSE_ARGS[@]}" --out "$WORK/bad2" >>"$WORK/bad.log" 2>&1; then
    for d in bad1 bad2; do
      grep -q "\"skipped\": \"$WORK/$d/depth_maps/00000003.pfm: truncated" "$WORK/$d/fusion_summary.json" ||
        fail "bad view: $d's summary does not say why 00000003 was skipped"
    done
    cmp -s "$WORK/bad1/fused.ply" "$WORK/bad2/fused.ply" || fail "bad view: fused.ply differs between 1 and 2 ranks"
    # The skip messages name each run's own folder; everything else must match.
    "$CHECK" compare "$WORK/bad1" "$WORK/bad2" --ignore cache --ignore skipped ||
      fail "bad view: outputs differ between 1 and 2 ranks"
  else
    cat "$WORK/bad.log"; fail "bad view: fusion failed"
  fi
fi

echo "mpirun test: $failures failures, $(( $(date +%s) - start )) s"
[ "$failures" -eq 0 ]
