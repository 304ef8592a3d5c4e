# igev_mvs_scene: torch-free MVS problem set-up (view selection, depth ranges, running COLMAP).
igev_add_library(NAME igev_mvs_scene
  SRCS view_selection.h view_selection.cc colmap_runner.h colmap_runner.cc mvs_scene.h mvs_scene.cc depth_outputs.h depth_outputs.cc depth_summary.h depth_summary.cc fusion_bridge.h fusion_bridge.cc
  PUBLIC_LINK_LIBS igev_io igev_fusion igev_base
  PRIVATE_LINK_LIBS nlohmann_json::nlohmann_json)
igev_add_test(NAME mvs_view_selection_test CTEST_NAME mvs/view_selection_test
  SRCS view_selection_test.cc LINK_LIBS igev_mvs_scene)

# igev_mvs_pipeline: the depth-estimation controller (joins io and the LibTorch network), its
# distribution over MPI ranks, and the whole job as one call (reconstruction.h).
igev_add_library(NAME igev_mvs_pipeline
  SRCS depth_estimator.h depth_estimator.cc distributed_depth.h distributed_depth.cc reconstruction.h reconstruction.cc
  PUBLIC_LINK_LIBS igev_mvs_scene igev_mvs_net igev_cluster igev_fusion
  PRIVATE_LINK_LIBS igev_state_dict nlohmann_json::nlohmann_json)
igev_add_test(NAME mvs_pipeline_test CTEST_NAME mvs/pipeline_test LABELS data
  SRCS pipeline_test.cc LINK_LIBS igev_mvs_pipeline igev_mvs_scene igev_synthetic igev_fusion)
igev_add_test(NAME mvs_colmap_runner_test CTEST_NAME mvs/colmap_runner_test
  SRCS colmap_runner_test.cc LINK_LIBS igev_mvs_scene igev_synthetic nlohmann_json::nlohmann_json)
igev_add_test(NAME mvs_reconstruction_test CTEST_NAME mvs/reconstruction_test LABELS data
  SRCS reconstruction_test.cc LINK_LIBS igev_mvs_pipeline igev_mvs_scene igev_synthetic igev_fusion)
