# igev_align: Sim(3) alignment of reconstructions to benchmark reference cameras (no LibTorch).
# Ceres, Open3D (ICP only) and nlohmann_json stay PRIVATE: no public header includes them.
igev_add_library(NAME igev_align
  SRCS
    sim3.h sim3.cc
    reference_cameras.h reference_cameras.cc
    transform.h transform.cc
    icp.h icp.cc
    align.h align.cc report.cc
  PUBLIC_LINK_LIBS igev_io Eigen3::Eigen
  PRIVATE_LINK_LIBS Ceres::ceres Open3D::Open3D nlohmann_json::nlohmann_json)

igev_add_test(NAME align_sim3_test CTEST_NAME align/sim3_test SRCS sim3_test.cc LINK_LIBS igev_align)
igev_add_test(NAME align_reference_cameras_test CTEST_NAME align/reference_cameras_test
  SRCS reference_cameras_test.cc LINK_LIBS igev_align)
igev_add_test(NAME align_align_test CTEST_NAME align/align_test SRCS align_test.cc
  LINK_LIBS igev_align nlohmann_json::nlohmann_json)
# Real data: COLMAP (CPU) on 12 temple-ring images, aligned to templeR_par.txt (about a minute on 2 cores).
igev_add_test(NAME align_temple_colmap_test CTEST_NAME align/temple_colmap_test SRCS temple_colmap_test.cc
  LINK_LIBS igev_align nlohmann_json::nlohmann_json LABELS data)
if(TARGET align_temple_colmap_test)
  set_tests_properties(align/temple_colmap_test PROPERTIES TIMEOUT 900)
endif()
