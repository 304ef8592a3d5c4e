# igev_eval: evaluation protocols (no LibTorch). The DTU protocol defines the library; other protocols
# (stereo metrics: EPE, bad-N, D1) live in their own fragment eval/<name>.cmake, included at the end,
# which adds its sources with target_sources(igev_eval PRIVATE ...) and its tests with igev_add_test.
#
# DTU point-cloud protocol (DTUeval-python, exact): MAT files via libmatio (linked directly, because
# its pkg-config adds -lhdf5 from a folder only libhdf5-dev fills), KD-tree via nanoflann (header-only).
set(IGEV_EVAL_DTU_SRCS
  mat_reader.h mat_reader.cc
  point_search.h point_search.cc
  dtu_eval.h dtu_eval.cc
  dtu_eval_run.h dtu_eval_run.cc)

igev_add_library(NAME igev_eval
  SRCS ${IGEV_EVAL_DTU_SRCS}
  PUBLIC_LINK_LIBS igev_io igev_base Eigen3::Eigen
  PRIVATE_LINK_LIBS ${MATIO_LIBRARY} nlohmann_json::nlohmann_json Threads::Threads)
target_include_directories(igev_eval PRIVATE ${MATIO_INCLUDE_DIR})

igev_add_test(NAME eval_dtu_eval_test CTEST_NAME eval/dtu_eval_test SRCS dtu_eval_test.cc
  LINK_LIBS igev_eval ${MATIO_LIBRARY} LABELS data)
if(TARGET eval_dtu_eval_test)
  target_include_directories(eval_dtu_eval_test PRIVATE ${MATIO_INCLUDE_DIR})  # writes .mat files raw
endif()

foreach(fragment stereo_metrics cloud_eval)
  include(${CMAKE_CURRENT_SOURCE_DIR}/${fragment}.cmake OPTIONAL)
endforeach()
