# igev_bench_stereo: IGEV-Stereo speed and peak memory per stage on synthetic pairs.
# Sources are named by this file's folder (see bench.cmake); IGEV_BENCH_CUDA_STATS is bench.cmake's.
if(TARGET igev_stereo_net AND TARGET igev_state_dict)
  igev_add_executable(NAME igev_bench_stereo SRCS ${CMAKE_CURRENT_LIST_DIR}/bench_stereo.cc
    LINK_LIBS igev_stereo_net igev_state_dict igev_app_common nlohmann_json::nlohmann_json)
  if(IGEV_BENCH_CUDA_STATS AND "${TORCH_LIBRARIES}" MATCHES "c10_cuda|torch_cuda")
    target_compile_definitions(igev_bench_stereo PRIVATE IGEV_WITH_CUDA)
  endif()
endif()
