# igev_eval: evaluation protocols (no LibTorch).
# - DTU point-cloud protocol (DTUeval-python, exact): MAT files via libmatio (linked directly, because
#   its pkg-config adds -lhdf5 from a folder only libhdf5-dev fills), KD-tree via nanoflann (header-only).
# - Stereo benchmarks: metrics (EPE, bad-t, D1 in the KITTI and the authors' sense), the OpenCV SGBM
#   baseline, the multi-pair runner with its reports, and the multi-view depth benchmark. The layouts
#   and ground truth are read by igev_io (io/stereo_datasets.h).
# - Depth maps against ground-truth depth maps: relative error per view (before fusion).
# - A point cloud against a ground-truth cloud: precision, recall, F-score at distance thresholds (the
#   Tanks and Temples / ETH3D arithmetic) and DTU-style accuracy / completeness means.
igev_add_library(NAME igev_eval
  SRCS
    mat_reader.h mat_reader.cc
    point_search.h point_search.cc
    dtu_eval.h dtu_eval.cc
    dtu_eval_run.h dtu_eval_run.cc
    stereo_metrics.h stereo_metrics.cc
    sgbm.h sgbm.cc
    stereo_metrics_run.h stereo_metrics_run.cc
    multiview_eval.h multiview_eval.cc
    cloud_eval.h cloud_eval.cc
    depth_map_eval.h depth_map_eval.cc
  PUBLIC_LINK_LIBS igev_io igev_base Eigen3::Eigen
  PRIVATE_LINK_LIBS ${MATIO_LIBRARY} nlohmann_json::nlohmann_json Threads::Threads)
target_include_directories(igev_eval PRIVATE ${MATIO_INCLUDE_DIR})

igev_add_test(NAME eval_dtu_eval_test CTEST_NAME eval/dtu_eval_test SRCS dtu_eval_test.cc
  LINK_LIBS igev_eval ${MATIO_LIBRARY} LABELS data)
if(TARGET eval_dtu_eval_test)
  target_include_directories(eval_dtu_eval_test PRIVATE ${MATIO_INCLUDE_DIR})  # writes .mat files raw
endif()

igev_add_test(NAME eval_stereo_metrics_test CTEST_NAME eval/stereo_metrics_test
  SRCS stereo_metrics_test.cc LINK_LIBS igev_eval LABELS data)
igev_add_test(NAME eval_sgbm_test CTEST_NAME eval/sgbm_test
  SRCS sgbm_test.cc LINK_LIBS igev_eval LABELS data)
igev_add_test(NAME eval_stereo_metrics_run_test CTEST_NAME eval/stereo_metrics_run_test
  SRCS stereo_metrics_run_test.cc LINK_LIBS igev_eval nlohmann_json::nlohmann_json LABELS data)
igev_add_test(NAME eval_multiview_eval_test CTEST_NAME eval/multiview_eval_test
  SRCS multiview_eval_test.cc LINK_LIBS igev_eval LABELS data)

igev_add_test(NAME eval_cloud_eval_test CTEST_NAME eval/cloud_eval_test
  SRCS cloud_eval_test.cc LINK_LIBS igev_eval nlohmann_json::nlohmann_json)
igev_add_test(NAME eval_depth_map_eval_test CTEST_NAME eval/depth_map_eval_test
  SRCS depth_map_eval_test.cc LINK_LIBS igev_eval nlohmann_json::nlohmann_json)

# igev_align: Sim(3) alignment of reconstructions to reference cameras (Ceres).
add_subdirectory(alignment)
