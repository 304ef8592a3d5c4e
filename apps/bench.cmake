# igev_bench_mvs: IGEV-MVS speed and peak memory per stage on synthetic inputs (apps/bench_mvs.cc);
# bin/igev_bench, its former name, is a link to it for one release.
# Sources are named by this file's folder so that scripts/lib/gpu_project (the network-only build of
# scripts/gpu_check.sh) can include this fragment too.
option(IGEV_BENCH_CUDA_STATS "Benchmarks: read the CUDA caching allocator's peak memory (c10/cuda headers) when the LibTorch has CUDA" ON)
if(TARGET igev_mvs_net AND TARGET igev_state_dict)
  igev_add_executable(NAME igev_bench_mvs SRCS ${CMAKE_CURRENT_LIST_DIR}/bench_mvs.cc
    LINK_LIBS igev_mvs_net igev_state_dict igev_app_common nlohmann_json::nlohmann_json)
  add_custom_command(TARGET igev_bench_mvs POST_BUILD
    COMMAND ${CMAKE_COMMAND} -E create_symlink igev_bench_mvs $<TARGET_FILE_DIR:igev_bench_mvs>/igev_bench)
  # A CUDA LibTorch lists c10_cuda / torch_cuda in TORCH_LIBRARIES; a CPU one (Debian's) does not.
  if(IGEV_BENCH_CUDA_STATS AND "${TORCH_LIBRARIES}" MATCHES "c10_cuda|torch_cuda")
    target_compile_definitions(igev_bench_mvs PRIVATE IGEV_WITH_CUDA)
  endif()
endif()

# scripts/gpu_check.sh --prepare (docs/gpu.md): the carry folder for a GPU machine, with the CPU
# references of the shipped models written by the two parity test binaries (about 20 s).
if(TESTS_ENABLED AND TARGET igev_mvs_test AND TARGET igev_stereo_test)
  add_test(NAME apps/gpu_check_prepare_test
    COMMAND sh -c "d=$0/gpu_check_prepare_test; CARRY_DIR=$d CPU_TEST_DIR=$1 bash scripts/gpu_check.sh --prepare && \
test -s $d/reference/igev_mvs_shipped.pt && test -s $d/reference/igev_stereo_shipped.pt && \
test -f $d/googletest/src/gtest-all.cc && test -f $d/include/CLI/CLI.hpp && test -f $d/include/nlohmann/json.hpp"
            ${PROJECT_BINARY_DIR} $<TARGET_FILE_DIR:igev_mvs_test>
    WORKING_DIRECTORY ${CMAKE_CURRENT_LIST_DIR}/..)
endif()
