#!/usr/bin/env bash
# Everything a GPU machine has to do for issue 34, in one call, time-boxed (docs/gpu.md):
#
#   scripts/gpu_check.sh --prepare          # here, on the CPU machine: fill build-gpu-carry/
#   scripts/gpu_check.sh OUT_DIR            # there: build, CUDA parity, benchmarks -> OUT_DIR
#
# --prepare copies what the GPU machine lacks into build-gpu-carry/ (ignored by git; the device
# tool's `carry` takes it along): GoogleTest's sources, the CLI11 and nlohmann-json headers, and the
# CPU references of the shipped models (written by the parity tests of a CPU build, $CPU_TEST_DIR,
# default build/tests, run with IGEV_WRITE_DEVICE_REFERENCE=1). Nothing is downloaded, there or here.
#
# OUT_DIR run, step by step, each under its own time limit and all within TOTAL_BUDGET seconds:
#   1. environment: GPU, driver, PyTorch (version, CUDA, C++ ABI, CMake prefix), compilers
#   2. configure scripts/lib/gpu_project (network-only build + the two benchmarks) against the
#      PyTorch's LibTorch: its own TorchConfig.cmake, or, if that fails (CUDA toolkit checks), a
#      minimal one written here from the wheel's headers and libraries (TORCH_CONFIG=real|minimal)
#   3. build igev_bench_mvs, igev_bench_stereo and the parity tests with all cores (ninja -k 0, so one
#      run shows every compile error); if only the benchmarks' CUDA statistics fail to compile,
#      rebuild them without (IGEV_BENCH_CUDA_STATS=OFF)
#   4. parity tests on $DEVICE: igev_mvs_test, igev_stereo_test, igev_core_layers_test
#      (IGEV_TEST_DEVICE; TF32 off, cuDNN deterministic; the shipped models against the carried CPU
#      references and against the CPU of the same process; the fixture tests run only where
#      ../shared/fixtures or $IGEV_SHARED_DIR exists, which the device tool does not send)
#   5. benchmarks on $DEVICE, float32 and bf16, JSON: igev_bench_mvs --sizes $MVS_SIZES --iters
#      $MVS_ITERS and igev_bench_stereo --sizes $STEREO_SIZES (with nvidia-smi sampling memory)
#   6. OPTIONAL, off by default (GPU_TRAIN=1): training throughput, see the step below
# Results: OUT_DIR/summary.md (read this first), OUT_DIR/results.json (benchmark rows, test
# counts, timings), OUT_DIR/logs.tar.gz (every log, gtest XML, nvidia-smi samples). Both are
# rewritten after each step, so a run cut short still returns what it finished.
#
# Environment (defaults for the GPU machine):
#   DEVICE=cuda  JOBS=$(nproc)  BUILD_DIR=build-gpu  CARRY_DIR=build-gpu-carry  TOTAL_BUDGET=540
#   TORCH_DIR (TorchConfig.cmake's folder; default: python3's torch.utils.cmake_prefix_path/Torch)
#   TORCH_CONFIG=auto|real|minimal  SKIP_BUILD=0  SKIP_TESTS=0  SKIP_BENCH=0
#   MVS_SIZES=5x512x640,5x1152x1600  MVS_ITERS=32  STEREO_SIZES=960x544,1248x384  STEREO_ITERS=32,16
#   REPEATS=5  WARMUP=2  BENCH_WEIGHTS=shipped|random  BENCH_BF16=1
#   CONFIGURE_TIMEOUT=150 BUILD_TIMEOUT=330 TEST_TIMEOUT=150 BENCH_TIMEOUT=150 (each step's cap)
#   On a CPU machine (testing this script): DEVICE=cpu TORCH_DIR=/usr/lib/x86_64-linux-gnu/cmake/Torch
#   and small sizes; TOTAL_BUDGET=0 removes the overall limit.
set -uo pipefail
ROOT=$(cd "$(dirname "$0")/.." && pwd)
cd "$ROOT"

CARRY_DIR=${CARRY_DIR:-build-gpu-carry}
[[ $CARRY_DIR = /* ]] || CARRY_DIR="$ROOT/$CARRY_DIR"

# ---------------------------------------------------------------------------------------------
# --prepare (CPU machine)
if [[ ${1:-} == --prepare ]]; then
  set -e
  CPU_TEST_DIR=${CPU_TEST_DIR:-build/tests}
  echo "gpu_check --prepare: filling $CARRY_DIR"
  rm -rf "$CARRY_DIR"
  mkdir -p "$CARRY_DIR/include" "$CARRY_DIR/reference"
  gtest_src=${GTEST_SOURCE_DIR:-/usr/src/googletest/googletest}
  if [[ -f $gtest_src/src/gtest-all.cc ]]; then
    mkdir -p "$CARRY_DIR/googletest"
    cp -r "$gtest_src/src" "$gtest_src/include" "$CARRY_DIR/googletest/"
    echo "  GoogleTest sources from $gtest_src"
  else
    echo "  no GoogleTest sources at $gtest_src (apt-get install googletest): the GPU run builds no tests" >&2
  fi
  for h in CLI/CLI.hpp nlohmann/json.hpp; do
    dir=$(dirname "$h")
    if [[ -f /usr/include/$h ]]; then
      cp -r "/usr/include/$dir" "$CARRY_DIR/include/"
      echo "  headers /usr/include/$dir"
    else
      echo "  missing /usr/include/$h (apt-get install libcli11-dev nlohmann-json3-dev)" >&2
      exit 1
    fi
  done
  # The CPU references of the shipped models: inputs and outputs written by the parity tests.
  wrote=0
  for t in igev_mvs_test igev_stereo_test; do
    if [[ -x $CPU_TEST_DIR/$t ]]; then
      IGEV_SOURCE_DIR="$ROOT" IGEV_DEVICE_REFERENCE_DIR="$CARRY_DIR/reference" IGEV_WRITE_DEVICE_REFERENCE=1 \
        IGEV_TEST_DEVICE=cpu "$CPU_TEST_DIR/$t" --gtest_filter='*ShippedModelOnTestDeviceMatchesCpu*' \
        >"$CARRY_DIR/reference/$t.log" 2>&1 || { cat "$CARRY_DIR/reference/$t.log"; exit 1; }
      grep -h 'wrote the device reference' "$CARRY_DIR/reference/$t.log" | sed 's/^/  /'
      wrote=$((wrote + 1))
    else
      echo "  no CPU build of $t in $CPU_TEST_DIR (set CPU_TEST_DIR): the GPU run compares the shipped model" \
           "with its own CPU only" >&2
    fi
  done
  {
    echo "prepared $(date -u +%FT%TZ) on $(hostname) from $(git -C "$ROOT" rev-parse --short HEAD 2>/dev/null)"
    echo "references written by $wrote CPU test binaries from $CPU_TEST_DIR"
    ls /usr/lib/x86_64-linux-gnu/libtorch.so* 2>/dev/null | head -1
  } >"$CARRY_DIR/PREPARED"
  tree_mib=$(git ls-files -co --exclude-standard -z | xargs -0 stat -c %s 2>/dev/null | awk '{s+=$1} END {printf "%.1f", s/1048576}')
  carry_mib=$(du -sm "$CARRY_DIR" | cut -f1)
  echo "gpu_check --prepare: carry $carry_mib MiB + working tree $tree_mib MiB (the device tool's limit: 64 MiB)"
  echo "Device call: command 'bash scripts/gpu_check.sh \$OUT', carry [\"$(basename "$CARRY_DIR")\"], timeout_s 600"
  exit 0
fi

OUT=${1:?usage: gpu_check.sh --prepare | gpu_check.sh OUT_DIR}
mkdir -p "$OUT"
OUT=$(cd "$OUT" && pwd)
DEVICE=${DEVICE:-cuda}
JOBS=${JOBS:-$(nproc)}
BUILD_DIR=${BUILD_DIR:-build-gpu}
[[ $BUILD_DIR = /* ]] || BUILD_DIR="$ROOT/$BUILD_DIR"
TOTAL_BUDGET=${TOTAL_BUDGET:-540}
TORCH_CONFIG=${TORCH_CONFIG:-auto}
MVS_SIZES=${MVS_SIZES:-5x512x640,5x1152x1600}
MVS_ITERS=${MVS_ITERS:-32}
STEREO_SIZES=${STEREO_SIZES:-960x544,1248x384}
STEREO_ITERS=${STEREO_ITERS:-32,16}
REPEATS=${REPEATS:-5}
WARMUP=${WARMUP:-2}
BENCH_WEIGHTS=${BENCH_WEIGHTS:-shipped}
BENCH_BF16=${BENCH_BF16:-1}
CONFIGURE_TIMEOUT=${CONFIGURE_TIMEOUT:-150}
BUILD_TIMEOUT=${BUILD_TIMEOUT:-330}
TEST_TIMEOUT=${TEST_TIMEOUT:-150}
BENCH_TIMEOUT=${BENCH_TIMEOUT:-150}
GPU_TRAIN=${GPU_TRAIN:-0}
LOGS="$BUILD_DIR/gpu_check_logs"
rm -rf "$LOGS"
mkdir -p "$LOGS"
SUMMARY="$OUT/summary.md"
RESULTS="$LOGS/results.jsonl"
: >"$RESULTS"
START=$(date +%s)

elapsed() { echo $(($(date +%s) - START)); }
say() { echo "$*" | tee -a "$SUMMARY"; }
# JSON string of a text (no python needed).
jstr() { printf '"%s"' "$(printf '%s' "$1" | sed 's/\\/\\\\/g; s/"/\\"/g' | tr '\n\t' '  ')"; }
record() { echo "$1" >>"$RESULTS"; }
# Rewrites OUT_DIR's results.json and logs.tar.gz from what exists now.
publish() {
  {
    echo '{"steps": ['
    sed '$!s/$/,/' "$RESULTS"
    echo '],'
    echo '"benchmarks": {'
    local first=1 f
    for f in "$LOGS"/bench_*.json; do
      [[ -s $f ]] || continue
      [[ $first == 1 ]] || echo ','
      first=0
      printf '"%s": ' "$(basename "$f" .json)"
      cat "$f"
    done
    echo '}}'
  } >"$OUT/results.json.tmp" && mv "$OUT/results.json.tmp" "$OUT/results.json"
  tar -czf "$OUT/logs.tar.gz.tmp" -C "$(dirname "$LOGS")" "$(basename "$LOGS")" 2>/dev/null &&
    mv "$OUT/logs.tar.gz.tmp" "$OUT/logs.tar.gz"
}
# Seconds a step may take: its cap, cut to what is left of TOTAL_BUDGET (minus 15 s to publish).
step_limit() {
  local cap=$1
  if [[ $TOTAL_BUDGET == 0 ]]; then echo "$cap"; return; fi
  local left=$((TOTAL_BUDGET - $(elapsed) - 15))
  ((left < cap)) && cap=$left
  echo "$cap"
}
# run_step NAME CAP LOG CMD...: runs CMD under the limit, records status and seconds.
run_step() {
  local name=$1 cap=$2 log=$3
  shift 3
  local limit
  limit=$(step_limit "$cap")
  if ((limit < 10)); then
    say "- $name: SKIPPED (no time left: $(elapsed) s of $TOTAL_BUDGET used)"
    record "{\"step\": \"$name\", \"status\": \"skipped\", \"reason\": \"budget\"}"
    publish
    return 124
  fi
  local t0 rc
  t0=$(date +%s)
  echo "== $name (limit $limit s): $*" >>"$log"
  timeout --signal=TERM --kill-after=10 "$limit" "$@" >>"$log" 2>&1
  rc=$?
  local secs=$(($(date +%s) - t0))
  local status=ok
  ((rc == 124 || rc == 137)) && status=timeout
  ((rc != 0 && rc != 124 && rc != 137)) && status="failed (exit $rc)"
  say "- $name: $status, ${secs} s (limit $limit s) [log: $(basename "$log")]"
  record "{\"step\": \"$name\", \"status\": $(jstr "$status"), \"seconds\": $secs, \"limit_s\": $limit, \"log\": \"$(basename "$log")\"}"
  publish
  return $rc
}

: >"$SUMMARY"
say "# gpu_check $(date -u +%FT%TZ)"
say ""
say "DEVICE=$DEVICE JOBS=$JOBS BUILD_DIR=$BUILD_DIR TOTAL_BUDGET=$TOTAL_BUDGET MVS_SIZES=$MVS_SIZES MVS_ITERS=$MVS_ITERS STEREO_SIZES=$STEREO_SIZES STEREO_ITERS=$STEREO_ITERS REPEATS=$REPEATS WARMUP=$WARMUP"
say ""

# ---------------------------------------------------------------------------------------------
# 1. Environment
ENV_LOG="$LOGS/env.txt"
{
  echo "## uname"; uname -a
  echo "## git"; git -C "$ROOT" log -1 --oneline 2>/dev/null; git -C "$ROOT" status --short 2>/dev/null | head -40
  echo "## carry"; cat "$CARRY_DIR/PREPARED" 2>/dev/null || echo "no $CARRY_DIR/PREPARED"
  echo "## nvidia-smi"; nvidia-smi 2>&1 | head -25
  nvidia-smi --query-gpu=name,driver_version,memory.total,clocks.max.sm --format=csv 2>&1
  echo "## compilers"; (c++ --version; cmake --version; ninja --version; nvcc --version) 2>&1 | grep -v '^$'
  echo "## nproc $(nproc), memory"; free -g 2>&1 | head -2
} >"$ENV_LOG" 2>&1
PY_TORCH=""
if python3 -c 'import torch' >/dev/null 2>&1; then
  PY_TORCH=$(python3 - <<'EOF' 2>&1
import os, torch, torch.utils
print("version", torch.__version__)
print("cuda", torch.version.cuda, "available", torch.cuda.is_available(),
      "device", torch.cuda.get_device_name(0) if torch.cuda.is_available() else "-")
print("cudnn", torch.backends.cudnn.version())
print("cxx11_abi", int(torch.compiled_with_cxx11_abi()))
print("cmake_prefix", torch.utils.cmake_prefix_path)
print("root", os.path.dirname(torch.__file__))
EOF
)
  echo "## python3 torch"$'\n'"$PY_TORCH" >>"$ENV_LOG"
fi
pyval() { echo "$PY_TORCH" | awk -v k="$1" '$1 == k {print $2}'; }
GPU_NAME=$(nvidia-smi --query-gpu=name --format=csv,noheader 2>/dev/null | head -1)
if [[ -n $PY_TORCH ]]; then
  py_desc="$(pyval version) (CUDA $(echo "$PY_TORCH" | awk '$1=="cuda"{print $2}'), cuDNN $(pyval cudnn))"
else
  py_desc="none (python3 has no torch)"
fi
say "- GPU: ${GPU_NAME:-none}; PyTorch: $py_desc; $(c++ --version 2>/dev/null | head -1); $(cmake --version 2>/dev/null | head -1)"
record "{\"step\": \"environment\", \"gpu\": $(jstr "${GPU_NAME:-none}"), \"python_torch\": $(jstr "$PY_TORCH")}"

# Torch locations.
TORCH_ROOT=$(pyval root)
if [[ -z ${TORCH_DIR:-} ]]; then
  prefix=$(pyval cmake_prefix)
  [[ -n $prefix ]] && TORCH_DIR="$prefix/Torch"
fi
if [[ -z ${TORCH_DIR:-} || ! -f $TORCH_DIR/TorchConfig.cmake ]]; then
  say "- no TorchConfig.cmake (TORCH_DIR='${TORCH_DIR:-}'; python3 has torch: $([[ -n $PY_TORCH ]] && echo yes || echo no))"
  publish
  exit 1
fi
if [[ -n $TORCH_ROOT && -d $TORCH_ROOT/include ]]; then
  TORCH_INC="$TORCH_ROOT/include"
  TORCH_LIB="$TORCH_ROOT/lib"
else  # a system LibTorch (Debian: TORCH_DIR=/usr/lib/<triplet>/cmake/Torch)
  TORCH_LIB=$(cd "$TORCH_DIR/../.." && pwd)
  TORCH_INC=/usr/include
  [[ -d $(cd "$TORCH_DIR/../../.." && pwd)/include/torch ]] && TORCH_INC=$(cd "$TORCH_DIR/../../.." && pwd)/include
fi
CXX_STD=""
grep -qs 'C++20 or later' "$TORCH_INC/torch/csrc/api/include/torch/all.h" && CXX_STD=20
ABI=$(pyval cxx11_abi)
say "- LibTorch: TORCH_DIR=$TORCH_DIR, headers $TORCH_INC, libraries $TORCH_LIB, C++ standard ${CXX_STD:-17}, CXX11 ABI ${ABI:-compiler default}"

# The minimal TorchConfig.cmake: the wheel's headers and shared libraries as one imported target,
# without the CUDA toolkit checks of the real one (nothing here compiles CUDA code).
write_minimal_config() {
  local dir="$BUILD_DIR/torch-minimal"
  mkdir -p "$dir"
  local libs="" l
  for l in torch torch_cpu c10 torch_cuda c10_cuda; do
    [[ -f $TORCH_LIB/lib$l.so ]] && libs+="$TORCH_LIB/lib$l.so;"
  done
  local incs="$TORCH_INC;$TORCH_INC/torch/csrc/api/include" c
  # CUDA runtime headers for c10/cuda (the benchmarks' allocator statistics): the first found.
  if [[ -f $TORCH_LIB/libtorch_cuda.so ]]; then
    for c in "$(dirname "$(command -v nvcc 2>/dev/null || echo /none/bin/nvcc)")/../include" /usr/local/cuda/include \
             "$TORCH_ROOT/../nvidia/cuda_runtime/include" "$TORCH_ROOT/../nvidia/cu13/include"; do
      if [[ -f $c/cuda_runtime_api.h ]]; then
        incs+=";$(cd "$c" && pwd)"
        break
      fi
    done
  fi
  # torch_cuda: an empty marker target, so that TORCH_LIBRARIES names CUDA as the real config's does
  # (apps/bench.cmake looks for it); the libraries themselves are all on `torch`, in one
  # --no-as-needed group (libtorch_cuda.so registers CUDA at load time, nothing calls it by name).
  local marker=""
  [[ -f $TORCH_LIB/libtorch_cuda.so ]] && marker=torch_cuda
  cat >"$dir/TorchConfig.cmake" <<EOF
# Written by scripts/gpu_check.sh: LibTorch at $TORCH_LIB as one imported target.
if(NOT TARGET torch)
  add_library(torch INTERFACE IMPORTED)
  set_target_properties(torch PROPERTIES
    INTERFACE_INCLUDE_DIRECTORIES "$incs"
    INTERFACE_LINK_LIBRARIES "-Wl,--no-as-needed;${libs}-Wl,--as-needed;-Wl,-rpath,$TORCH_LIB")
  if("$marker" STREQUAL "torch_cuda")
    add_library(torch_cuda INTERFACE IMPORTED)
  endif()
endif()
set(TORCH_INCLUDE_DIRS "$incs")
set(TORCH_LIBRARIES torch $marker)
set(TORCH_CXX_FLAGS "${ABI:+-D_GLIBCXX_USE_CXX11_ABI=$ABI}")
set(TORCH_INSTALL_PREFIX "$(cd "$TORCH_LIB/.." && pwd)")
set(Torch_FOUND TRUE)
set(Torch_VERSION "$(pyval version)")
EOF
  echo "$dir"
}

# ---------------------------------------------------------------------------------------------
# 2. Configure
GTEST_SRC=""
for g in "$CARRY_DIR/googletest" /usr/src/googletest/googletest; do
  [[ -f $g/src/gtest-all.cc ]] && { GTEST_SRC=$g; break; }
done
EXTRA_INC=""
[[ -f $CARRY_DIR/include/CLI/CLI.hpp ]] && EXTRA_INC="$CARRY_DIR/include"
TESTS_ENABLED=ON
[[ -z $GTEST_SRC ]] && ! ls /usr/lib/*/cmake/GTest/GTestConfig.cmake >/dev/null 2>&1 && TESTS_ENABLED=OFF
cmake_args() {  # torch_dir: the configure command line
  echo cmake -S "$ROOT/scripts/lib/gpu_project" -B "$BUILD_DIR" -G Ninja -DCMAKE_BUILD_TYPE=Release \
    -DTorch_DIR="$1" -DTESTS_ENABLED=$TESTS_ENABLED -DIGEV_GTEST_SOURCE_DIR="$GTEST_SRC" \
    -DIGEV_EXTRA_INCLUDE_DIR="$EXTRA_INC" -DIGEV_TORCH_CXX11_ABI="$ABI" -DIGEV_TORCH_CXX_STANDARD="$CXX_STD"
}
CONF_LOG="$LOGS/configure.log"
configured=0
if [[ ${SKIP_BUILD:-0} == 1 && -f $BUILD_DIR/build.ninja ]]; then
  configured=1
  say "- configure: skipped (SKIP_BUILD=1, $BUILD_DIR exists)"
else
  if [[ $TORCH_CONFIG != minimal ]]; then
    run_step "configure (TorchConfig of the LibTorch)" "$CONFIGURE_TIMEOUT" "$CONF_LOG" $(cmake_args "$TORCH_DIR") &&
      configured=1
  fi
  if [[ $configured == 0 && $TORCH_CONFIG != real ]]; then
    rm -rf "$BUILD_DIR/CMakeCache.txt" "$BUILD_DIR/CMakeFiles"
    min_dir=$(write_minimal_config)
    run_step "configure (minimal TorchConfig, $min_dir)" "$CONFIGURE_TIMEOUT" "$CONF_LOG" $(cmake_args "$min_dir") &&
      configured=1
  fi
fi
if [[ $configured == 0 ]]; then
  say ""
  say "Configure failed: tail of $CONF_LOG:"
  say '```'
  tail -30 "$CONF_LOG" | tee -a "$SUMMARY"
  say '```'
  publish
  exit 1
fi
grep -h 'gpu_project: Torch' "$CONF_LOG" 2>/dev/null | tail -1 | sed 's/^-- /- /' | tee -a "$SUMMARY"

# ---------------------------------------------------------------------------------------------
# 3. Build
TEST_TARGETS="igev_mvs_test igev_stereo_test igev_core_layers_test"
have_target() { ninja -C "$BUILD_DIR" -t targets all 2>/dev/null | grep -q "^$1:"; }
targets="igev_bench_mvs igev_bench_stereo"
for t in $TEST_TARGETS; do have_target "$t" && targets+=" $t"; done
BUILD_LOG="$LOGS/build.log"
if [[ ${SKIP_BUILD:-0} != 1 || ! -x $BUILD_DIR/bin/igev_bench_mvs ]]; then
  run_step "build ($targets, -j$JOBS)" "$BUILD_TIMEOUT" "$BUILD_LOG" ninja -C "$BUILD_DIR" -k 0 -j "$JOBS" $targets
  build_rc=$?
  if ((build_rc != 0 && build_rc != 124 && build_rc != 137)) &&
     grep -q 'bench_\(mvs\|stereo\)\.cc.*error\|CUDACachingAllocator' "$BUILD_LOG"; then
    say "  (the benchmarks failed to compile; again without their CUDA allocator statistics)"
    run_step "build benchmarks without CUDA statistics" "$BUILD_TIMEOUT" "$BUILD_LOG" \
      bash -c "cmake -DIGEV_BENCH_CUDA_STATS=OFF '$BUILD_DIR' && ninja -C '$BUILD_DIR' -k 0 -j $JOBS igev_bench_mvs igev_bench_stereo"
  fi
  errors=$(grep -c 'error:' "$BUILD_LOG")
  if ((errors > 0)); then
    say "  compile errors ($errors lines), first ones:"
    say '```'
    grep -m 25 -B2 'error:' "$BUILD_LOG" | cut -c1-300 | tee -a "$SUMMARY"
    say '```'
  fi
fi
export LD_LIBRARY_PATH="$TORCH_LIB${LD_LIBRARY_PATH:+:$LD_LIBRARY_PATH}"

# ---------------------------------------------------------------------------------------------
# 4. Parity tests on the device
SHARED_NOTE="no ../shared here: fixture tests skip"
if [[ -n ${IGEV_SHARED_DIR:-} && -d ${IGEV_SHARED_DIR:-} ]] || [[ -d $ROOT/../shared/fixtures ]]; then
  SHARED_NOTE="shared folder present: fixture tests run"
fi
if [[ ${SKIP_TESTS:-0} != 1 ]]; then
  say ""
  say "## Parity tests on $DEVICE ($SHARED_NOTE)"
  for t in $TEST_TARGETS; do
    bin="$BUILD_DIR/igev/tests/$t"
    if [[ ! -x $bin ]]; then
      say "- $t: not built"
      record "{\"step\": \"test $t\", \"status\": \"not built\"}"
      continue
    fi
    log="$LOGS/test_$t.log"
    IGEV_TEST_DEVICE=$DEVICE IGEV_SOURCE_DIR="$ROOT" IGEV_DEVICE_REFERENCE_DIR="$CARRY_DIR/reference" \
      run_step "test $t on $DEVICE" "$TEST_TIMEOUT" "$log" "$bin" --gtest_output="xml:$LOGS/test_$t.xml"
    # gtest's closing counts, failures, skips and the margins the tests print.
    {
      grep -E '^\[  (PASSED|FAILED|SKIPPED) |^\[  FAILED  \]|worst diff/tolerance|device parity' "$log" | sort -u | sed 's/^/    /'
    } | tee -a "$SUMMARY"
    passed=$(grep -oE '^\[  PASSED  \] [0-9]+' "$log" | grep -oE '[0-9]+$' | tail -1)
    failed=$(grep -cE '^\[  FAILED  \] [A-Za-z]' "$log")
    skipped=$(grep -cE '^\[  SKIPPED \] [A-Za-z]' "$log")
    record "{\"step\": \"test summary $t\", \"device\": \"$DEVICE\", \"passed\": ${passed:-0}, \"failed\": $failed, \"skipped\": $skipped}"
  done
  publish
fi

# ---------------------------------------------------------------------------------------------
# 5. Benchmarks
# nvidia-smi samples of the GPU's used memory while a command runs (max in MiB -> $2).
SMI_PID=""
smi_start() {
  SMI_PID=""
  command -v nvidia-smi >/dev/null 2>&1 || return 0
  nvidia-smi --query-gpu=timestamp,memory.used,utilization.gpu --format=csv,noheader,nounits -lms 200 >"$1" 2>/dev/null &
  SMI_PID=$!
}
smi_stop() {  # csv
  [[ -n $SMI_PID ]] || return 0
  kill "$SMI_PID" 2>/dev/null
  wait "$SMI_PID" 2>/dev/null
  local max
  max=$(awk -F', *' '$2+0 > m {m = $2+0} END {print m+0}' "$1")
  say "    nvidia-smi: max memory.used $max MiB over the run (whole GPU: context, caching allocator, other processes)"
}
bench() {  # name binary args...
  local name=$1 bin=$2
  shift 2
  if [[ ! -x $BUILD_DIR/bin/$bin ]]; then
    say "- $name: $bin not built"
    return
  fi
  local log="$LOGS/$name.log" smi="$LOGS/$name.nvidia-smi.csv"
  smi_start "$smi"
  run_step "$name" "$BENCH_TIMEOUT" "$log" "$BUILD_DIR/bin/$bin" --device "$DEVICE" --repeats "$REPEATS" \
    --warmup "$WARMUP" --json "$LOGS/$name.json" "$@"
  smi_stop "$smi"
  # The table the benchmark prints.
  say '```'
  grep -E '^\||^\* ' "$log" | tee -a "$SUMMARY"
  say '```'
  publish
}
if [[ ${SKIP_BENCH:-0} != 1 ]]; then
  say ""
  say "## Benchmarks on $DEVICE (${GPU_NAME:-no GPU}); weights: $BENCH_WEIGHTS"
  mvs_w=() stereo_w=()
  if [[ $BENCH_WEIGHTS == shipped ]]; then
    mvs_w=(--weights "$ROOT/data/models/igev_mvs.ckpt")
    stereo_w=(--weights "$ROOT/data/models/igev_stereo.ckpt")
  fi
  bench bench_mvs_fp32 igev_bench_mvs --sizes "$MVS_SIZES" --iters "$MVS_ITERS" "${mvs_w[@]}"
  bench bench_stereo_fp32 igev_bench_stereo --sizes "$STEREO_SIZES" --iters "$STEREO_ITERS" "${stereo_w[@]}"
  if [[ $BENCH_BF16 == 1 ]]; then
    bench bench_mvs_bf16 igev_bench_mvs --sizes "$MVS_SIZES" --iters "$MVS_ITERS" --bf16 "${mvs_w[@]}"
    bench bench_stereo_bf16 igev_bench_stereo --sizes "$STEREO_SIZES" --iters "$STEREO_ITERS" --bf16 "${stereo_w[@]}"
  fi
fi

# ---------------------------------------------------------------------------------------------
# 6. OPTIONAL (GPU_TRAIN=1, off by default): training on the GPU.
# The C++ trainer (training/, mvs/training, stereo/training; apps/train.cc: igev_train --device cuda) reads its data sets
# through igev_io, which needs OpenCV and Open3D: neither exists on the GPU machine, so the
# network-only build has no trainer. What this step can do there is time training steps of the
# networks alone (forward in train mode, the authors' loss, backward, AdamW) once a benchmark mode
# for it exists; until then it reports that and does nothing.
if [[ $GPU_TRAIN == 1 ]]; then
  say ""
  say "## Training (GPU_TRAIN=1)"
  if "$BUILD_DIR/bin/igev_bench_mvs" --help 2>/dev/null | grep -q -- '--train-steps'; then
    bench train_mvs igev_bench_mvs --sizes 5x512x640 --iters 22 --train-steps 20
  else
    say "- not available: the trainer needs igev_io (OpenCV, Open3D), absent on the GPU machine; see docs/gpu.md"
  fi
fi

say ""
say "Total: $(elapsed) s"
publish
# Failed tests or steps make the exit status 1 (the summary says which).
if grep -qE ': (failed|timeout)' "$SUMMARY" || grep -q '"failed": [1-9]' "$RESULTS"; then exit 1; fi
exit 0
