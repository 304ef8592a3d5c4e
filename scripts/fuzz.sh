#!/usr/bin/env bash
# Builds the libFuzzer targets (tests/fuzz/) with clang, AddressSanitizer and UndefinedBehaviorSanitizer
# in build-fuzz/, then runs each for SECONDS and reports executions, coverage (cov = edges,
# ft = features), corpus size and crashes per target. Exit status 1 if any target crashed, leaked,
# hung or ran out of memory (the input is saved in build-fuzz/artifacts/<target>/; copy it to
# tests/fuzz/regressions/<target>/ once the reader is fixed).
#
#   scripts/fuzz.sh SECONDS [TARGET...]     e.g. scripts/fuzz.sh 600 (10 min each), scripts/fuzz.sh 5 pfm
#   JOBS=2 scripts/fuzz.sh 120               run two targets at a time
#   FUZZ_BUILD_DIR=... BUILD_JOBS=...        build folder (default build-fuzz), compile jobs (default nproc)
#   FUZZ_RSS_MB=2048 FUZZ_TIMEOUT_S=10       memory limit per target (MB) and per-input hang limit (s)
#
# The build is incremental (Ninja); only the reader libraries and the fuzz binaries are compiled.
# Each target mutates a working corpus in build-fuzz/corpus/<target>/ (kept between runs), seeded
# from tests/fuzz/corpus/<target>/ and tests/fuzz/regressions/<target>/, with the format's dictionary
# tests/fuzz/dict/<format>.dict. Needs Debian's clang and libclang-rt-14-dev.
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT=$(pwd)

if [ $# -lt 1 ] || ! [[ "$1" =~ ^[0-9]+$ ]]; then
  sed -n '2,17p' "$0" | sed 's/^# \{0,1\}//'
  exit 2
fi
SECONDS_EACH=$1
shift

BUILD_DIR=${FUZZ_BUILD_DIR:-build-fuzz}
BUILD_JOBS=${BUILD_JOBS:-$(nproc)}
JOBS=${JOBS:-1}
RSS_MB=${FUZZ_RSS_MB:-2048}
TIMEOUT_S=${FUZZ_TIMEOUT_S:-10}

ALL_TARGETS=(colmap_cameras_bin colmap_cameras_txt colmap_images_bin colmap_images_txt
  colmap_points3d_bin colmap_points3d_txt ply_cloud ply_mesh pfm colmap_array
  mvsnet_cam mvsnet_pair checkpoint checkpoint_zip checkpoint_pickle mat
  middlebury_calib middlebury_par strecha_camera)
if [ $# -gt 0 ]; then TARGETS=("$@"); else TARGETS=("${ALL_TARGETS[@]}"); fi

# The dictionary of each target's format.
dict_for() {
  case "$1" in
    colmap_*_bin) echo colmap_bin ;;
    colmap_array) echo colmap_array ;;
    colmap_*_txt) echo colmap_txt ;;
    ply_*) echo ply ;;
    checkpoint*) echo checkpoint ;;
    *) echo "$1" ;;
  esac
}

for tool in clang clang++; do
  command -v "$tool" >/dev/null || { echo "fuzz.sh: $tool not found (apt-get install clang libclang-rt-14-dev)" >&2; exit 2; }
done

SAN_FLAGS="-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer"
if [ ! -f "$BUILD_DIR/build.ninja" ]; then
  cmake -S . -B "$BUILD_DIR" -G Ninja \
    -DCMAKE_C_COMPILER=clang -DCMAKE_CXX_COMPILER=clang++ \
    -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -g" \
    -DCMAKE_CXX_FLAGS="$SAN_FLAGS" -DCMAKE_C_FLAGS="$SAN_FLAGS" \
    -DFUZZING_ENABLED=ON -DTESTS_ENABLED=ON >"$BUILD_DIR.configure.log" 2>&1 ||
    { cat "$BUILD_DIR.configure.log" >&2; rm -f "$BUILD_DIR/build.ninja"; exit 2; }
fi
build_targets=()
for t in "${TARGETS[@]}"; do build_targets+=("fuzz_$t"); done
cmake --build "$BUILD_DIR" -j "$BUILD_JOBS" --target "${build_targets[@]}"

export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1:abort_on_error=1:symbolize=1}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}
LOG_DIR="$BUILD_DIR/logs"
mkdir -p "$LOG_DIR"

run_one() {
  local t=$1
  local bin="$BUILD_DIR/fuzz/fuzz_$t"
  local work="$BUILD_DIR/corpus/$t" art="$BUILD_DIR/artifacts/$t"
  mkdir -p "$work" "$art"
  local seeds=()
  for d in "tests/fuzz/corpus/$t" "tests/fuzz/regressions/$t"; do [ -d "$d" ] && seeds+=("$d"); done
  local dict="tests/fuzz/dict/$(dict_for "$t").dict" dict_arg=()
  [ -f "$dict" ] && dict_arg=(-dict="$dict")
  local rc=0
  "$bin" -max_total_time="$SECONDS_EACH" -timeout="$TIMEOUT_S" -rss_limit_mb="$RSS_MB" \
    -print_final_stats=1 -artifact_prefix="$art/" "${dict_arg[@]}" "$work" "${seeds[@]}" \
    >"$LOG_DIR/$t.log" 2>&1 || rc=$?
  echo "$rc" >"$LOG_DIR/$t.rc"
}

echo "fuzz.sh: ${#TARGETS[@]} targets, ${SECONDS_EACH} s each, $JOBS at a time; logs in $LOG_DIR/"
running=0
for t in "${TARGETS[@]}"; do
  run_one "$t" &
  running=$((running + 1))
  if [ "$running" -ge "$JOBS" ]; then
    wait -n || true
    running=$((running - 1))
  fi
done
wait || true

failed=0
printf '%-22s %12s %8s %8s %7s  %s\n' target execs cov ft corpus result
for t in "${TARGETS[@]}"; do
  log="$LOG_DIR/$t.log"
  rc=$(cat "$LOG_DIR/$t.rc" 2>/dev/null || echo 99)
  execs=$(grep -o 'stat::number_of_executed_units: [0-9]*' "$log" | tail -1 | awk '{print $2}')
  last=$(grep -E '^#[0-9]+' "$log" | grep -E 'cov: [0-9]+' | tail -1 || true)
  cov=$(echo "$last" | grep -o 'cov: [0-9]*' | awk '{print $2}')
  ft=$(echo "$last" | grep -o 'ft: [0-9]*' | awk '{print $2}')
  corp=$(echo "$last" | grep -o 'corp: [0-9]*' | awk '{print $2}')
  result=ok
  if [ "$rc" != 0 ]; then
    failed=1
    artifact=$(grep -o "Test unit written to [^ ]*" "$log" | tail -1 | awk '{print $5}')
    kind=$(grep -oE 'ERROR: (AddressSanitizer|LeakSanitizer|UndefinedBehaviorSanitizer|libFuzzer): [a-z-]+( signal)?' "$log" |
      head -1 | sed 's/ERROR: //')
    [ -z "$kind" ] && kind=$(grep -m1 -oE 'runtime error: .*|FUZZ_CHECK failed.*|round trip rejected.*|terminate called.*' "$log" || true)
    result="CRASH (rc $rc) ${kind:-see log}: ${artifact:-no artifact} ; log $log"
  fi
  printf '%-22s %12s %8s %8s %7s  %s\n' "$t" "${execs:-?}" "${cov:-?}" "${ft:-?}" "${corp:-?}" "$result"
done
exit "$failed"
