# igev_eval (DTU point-cloud protocol, stereo metrics) is defined in eval.cmake.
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

# Stereo benchmarks (no LibTorch): metrics (EPE, bad-t, D1 in the KITTI and the authors' sense),
# ground-truth readers and folder layouts, the OpenCV SGBM baseline and the multi-pair runner with
# its reports. Included by eval.cmake; the sources join the igev_eval library.
target_sources(igev_eval PRIVATE
  stereo_metrics.h stereo_metrics.cc
  stereo_datasets.h stereo_datasets.cc
  sgbm.h sgbm.cc
  stereo_metrics_run.h stereo_metrics_run.cc
  multiview_eval.h multiview_eval.cc)

igev_add_test(NAME eval_stereo_metrics_test CTEST_NAME eval/stereo_metrics_test
  SRCS stereo_metrics_test.cc LINK_LIBS igev_eval)
igev_add_test(NAME eval_stereo_datasets_test CTEST_NAME eval/stereo_datasets_test
  SRCS stereo_datasets_test.cc LINK_LIBS igev_eval LABELS data)
igev_add_test(NAME eval_sgbm_test CTEST_NAME eval/sgbm_test
  SRCS sgbm_test.cc LINK_LIBS igev_eval LABELS data)
igev_add_test(NAME eval_stereo_metrics_run_test CTEST_NAME eval/stereo_metrics_run_test
  SRCS stereo_metrics_run_test.cc LINK_LIBS igev_eval nlohmann_json::nlohmann_json LABELS data)
igev_add_test(NAME eval_multiview_eval_test CTEST_NAME eval/multiview_eval_test
  SRCS multiview_eval_test.cc LINK_LIBS igev_eval LABELS data)

# Point cloud against a ground-truth cloud: precision, recall, F-score at distance thresholds (the
# Tanks and Temples / ETH3D arithmetic) and DTU-style accuracy / completeness means. Included by
# eval.cmake; the sources join the igev_eval library and reuse its thinning and KD-tree.
target_sources(igev_eval PRIVATE cloud_eval.h cloud_eval.cc)

igev_add_test(NAME eval_cloud_eval_test CTEST_NAME eval/cloud_eval_test
  SRCS cloud_eval_test.cc LINK_LIBS igev_eval nlohmann_json::nlohmann_json)

# igev_align: Sim(3) alignment of reconstructions to reference cameras (Ceres).
add_subdirectory(alignment)
