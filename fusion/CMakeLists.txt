# igev_fusion: depth-map fusion and meshing (no LibTorch), in fusion.cmake.
# igev_fusion: depth-map fusion (the authors' dynamic filter and a fixed-threshold filter) and
# Poisson meshing. No LibTorch. Open3D stays PRIVATE: only meshing.cc includes its headers.
igev_add_library(NAME igev_fusion
  SRCS
    fusion_input.h fusion_input.cc
    view_cache.h view_cache.cc
    consistency.h consistency.cc
    point_normals.h point_normals.cc
    fusion.h fusion.cc fusion_io.cc
    meshing.h meshing.cc
    cloud_render.h cloud_render.cc
  PUBLIC_LINK_LIBS igev_io igev_base igev_cluster Eigen3::Eigen ${OpenCV_LIBS}
  PRIVATE_LINK_LIBS Open3D::Open3D nlohmann_json::nlohmann_json)
# The dynamic filter reproduces numpy's float32 arithmetic exactly (consistency.cc): no FMA contraction.
target_compile_options(igev_fusion PRIVATE -ffp-contract=off)

igev_add_test(NAME fusion_consistency_test CTEST_NAME fusion/consistency_test SRCS consistency_test.cc
  LINK_LIBS igev_fusion)
igev_add_test(NAME fusion_view_cache_test CTEST_NAME fusion/view_cache_test SRCS view_cache_test.cc
  LINK_LIBS igev_fusion)
igev_add_test(NAME fusion_fusion_test CTEST_NAME fusion/fusion_test SRCS fusion_test.cc
  LINK_LIBS igev_fusion nlohmann_json::nlohmann_json)
igev_add_test(NAME fusion_fusion_dtu_test CTEST_NAME fusion/fusion_dtu_test SRCS fusion_dtu_test.cc
  LINK_LIBS igev_fusion LABELS data)
igev_add_test(NAME fusion_cloud_render_test CTEST_NAME fusion/cloud_render_test SRCS cloud_render_test.cc
  LINK_LIBS igev_fusion)
igev_add_test(NAME fusion_meshing_test CTEST_NAME fusion/meshing_test SRCS meshing_test.cc
  LINK_LIBS igev_fusion)
