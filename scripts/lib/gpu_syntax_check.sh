#!/usr/bin/env bash
# Compiles (syntax only, no objects) every source that scripts/gpu_check.sh builds against another
# LibTorch's headers, to find API changes without that LibTorch's libraries or a GPU:
#
#   scripts/lib/gpu_syntax_check.sh TORCH_INCLUDE_DIR [CUDA_INCLUDE_DIR]
#
# TORCH_INCLUDE_DIR holds torch/, ATen/, c10/ (e.g. a libtorch-dev of Debian testing/unstable
# unpacked with dpkg -x: <dir>/usr/include). With CUDA_INCLUDE_DIR (cuda_runtime_api.h; e.g.
# nvidia-cuda-dev's usr/include) the benchmarks are also checked with IGEV_WITH_CUDA (their c10/cuda
# allocator statistics). The C++ standard follows the headers (C++20 where they demand it).
# Environment: JOBS (default 2), CXX (default g++), FILES (override the list). Logs in $LOG_DIR
# (default /tmp/igev_syntax_check). Exit status 1 if any file fails.
set -uo pipefail
cd "$(dirname "$0")/../.."
inc=${1:?usage: gpu_syntax_check.sh TORCH_INCLUDE_DIR [CUDA_INCLUDE_DIR]}
cuda_inc=${2:-}
CXX=${CXX:-g++}
JOBS=${JOBS:-2}
LOG_DIR=${LOG_DIR:-/tmp/igev_syntax_check}
mkdir -p "$LOG_DIR"
std=c++17
grep -qs 'C++20 or later' "$inc/torch/csrc/api/include/torch/all.h" && std=c++20
version=$(grep -hs '#define TORCH_VERSION_M[AI]' "$inc/torch/headeronly/version.h" "$inc/torch/csrc/api/include/torch/version.h" |
          awk '{printf "%s%s", sep, $3; sep="."}')
echo "gpu_syntax_check: LibTorch ${version:-?} headers at $inc, -std=$std"
files=${FILES:-"$(ls io/base/*.cc io/checkpoint/*.cc stereo/core/*.cc | grep -v _test.cc)
stereo/stereo_modules.cc stereo/igev_stereo.cc mvs/mvs_modules.cc mvs/igev_mvs.cc
apps/app_util.cc apps/bench_util.cc apps/bench_mvs.cc apps/bench_stereo.cc
tests/test_main.cc tests/testing.cc mvs/igev_mvs_test.cc stereo/igev_stereo_test.cc stereo/core/layers_test.cc"}
check() {  # file [extra flags...]
  local f=$1; shift
  local log="$LOG_DIR/$(echo "$f$*" | tr '/ =' '___').log"
  if nice -n 15 "$CXX" -std="$std" -fsyntax-only -Wall -Wextra -Wno-unused-parameter -I. \
       -isystem "$inc" -isystem "$inc/torch/csrc/api/include" "$@" "$f" >"$log" 2>&1; then
    echo "ok   $f $*"
  else
    echo "FAIL $f $* ($(grep -c 'error' "$log") error lines: $log)"
    grep -m5 'error' "$log" | sed 's/^/       /'
    return 1
  fi
}
export -f check
export CXX std inc LOG_DIR
list=$(for f in $files; do echo "$f"; done)
if [[ -n $cuda_inc ]]; then
  list+=$'\n'"apps/bench_mvs.cc -DIGEV_WITH_CUDA -isystem $cuda_inc"
  list+=$'\n'"apps/bench_stereo.cc -DIGEV_WITH_CUDA -isystem $cuda_inc"
fi
out=$(echo "$list" | xargs -P "$JOBS" -I{} bash -c 'check {}')
echo "$out" | sort -k2
failed=$(echo "$out" | grep -c '^FAIL')
echo "gpu_syntax_check: $(echo "$out" | grep -c '^ok') ok, $failed failed"
[[ $failed == 0 ]]
