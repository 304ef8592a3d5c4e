# igev_mvs_scene: torch-free MVS problem set-up (view selection, depth ranges, running COLMAP).
igev_add_library(NAME igev_mvs_scene
  SRCS view_selection.h view_selection.cc colmap_runner.h colmap_runner.cc mvs_scene.h mvs_scene.cc depth_outputs.h depth_outputs.cc
  PUBLIC_LINK_LIBS igev_io igev_base)
igev_add_test(NAME mvs_view_selection_test CTEST_NAME mvs/view_selection_test
  SRCS view_selection_test.cc LINK_LIBS igev_mvs_scene)
