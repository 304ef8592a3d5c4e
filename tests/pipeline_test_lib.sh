# Shared set-up of the shell tests that run the MVS pipeline on the synthetic demo scene
# (tests/resume/resume_test.sh, tests/cluster/mpirun_test.sh). Source it with SYNTH and NAME set:
# it finds the fixture weights (exit 77 to skip, or 1 with IGEV_REQUIRE_SHARED=1), makes WORK (removed
# at exit, with any background job, unless IGEV_KEEP_TEST_DIRS=1), defines fail / $failures, renders
# the 8-view demo scene at 160x128 into $SCENE and sets DEPTH_ARGS / FUSE_ARGS (fixture weights,
# 128x96 working size, 1 GRU iteration, 3 views, 1 thread).
SRC_DIR=${IGEV_SOURCE_DIR:-$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)}
SHARED=${IGEV_SHARED_DIR:-$SRC_DIR/../shared}
WEIGHTS=$SHARED/fixtures/igev_mvs/weights.ckpt
if [ ! -f "$WEIGHTS" ]; then
  if [ "${IGEV_REQUIRE_SHARED:-0}" = 1 ]; then echo "FAIL: missing $WEIGHTS" >&2; exit 1; fi
  echo "SKIP: $WEIGHTS not found (set IGEV_SHARED_DIR)"; exit 77
fi
WORK=$(mktemp -d "${TMPDIR:-/tmp}/igev_${NAME}_XXXXXX")
cleanup() {
  local pids
  pids=$(jobs -p)
  [ -n "$pids" ] && kill -9 $pids 2>/dev/null
  if [ "${IGEV_KEEP_TEST_DIRS:-0}" = 1 ]; then echo "kept $WORK"; else rm -rf "$WORK"; fi
}
trap cleanup EXIT
export IGEV_LOG_LEVEL=warning
shopt -s nullglob globstar

failures=0
fail() { echo "FAIL: $*"; failures=$((failures + 1)); }

SCENE=$WORK/scene
"$SYNTH" --kind demo --out "$SCENE" --views 8 --width 160 --height 128 --no-effects >"$WORK/synth.log" 2>&1 ||
  { cat "$WORK/synth.log"; echo "FAIL: igev_synth"; exit 1; }
DEPTH_ARGS=(depth --dtu "$SCENE" --weights "$WEIGHTS" --width 128 --height 96 --iters 1 --views 3 --threads 1)
FUSE_ARGS=(fuse --dtu "$SCENE")
