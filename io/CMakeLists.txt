add_subdirectory(base)
add_subdirectory(checkpoint)
if(IGEV_NETWORK_ONLY)
  return()
endif()

# igev_io: readers and writers of every file format the pipeline touches (no LibTorch).
# PLY is hand-written (see point_cloud.cc for why); Open3D is only linked by the PLY test, which
# checks that files cross between Open3D and igev_io in both directions.
igev_add_library(NAME igev_io
  SRCS
    colmap_model.h colmap_model.cc colmap_model_text.cc
    mvsnet_io.h mvsnet_io.cc
    depth_io.h depth_io.cc
    image_io.h image_io.cc
    stereo_resample.h stereo_resample.cc
    middlebury_calib.h middlebury_calib.cc
    stereo_datasets.h stereo_datasets.cc
    multibaseline.h multibaseline.cc
    point_cloud.h point_cloud.cc ply_format.h ply_format.cc
  PUBLIC_LINK_LIBS igev_base Eigen3::Eigen ${OpenCV_LIBS})
target_include_directories(igev_io PUBLIC ${OpenCV_INCLUDE_DIRS})

igev_add_test(NAME io_base_test CTEST_NAME io/base_test SRCS base_test.cc LINK_LIBS igev_base)
igev_add_test(NAME io_colmap_model_test CTEST_NAME io/colmap_model_test SRCS colmap_model_test.cc
  LINK_LIBS igev_io LABELS data)
igev_add_test(NAME io_mvsnet_io_test CTEST_NAME io/mvsnet_io_test SRCS mvsnet_io_test.cc
  LINK_LIBS igev_io LABELS data)
igev_add_test(NAME io_depth_io_test CTEST_NAME io/depth_io_test SRCS depth_io_test.cc
  LINK_LIBS igev_io LABELS data)
igev_add_test(NAME io_image_io_test CTEST_NAME io/image_io_test SRCS image_io_test.cc
  LINK_LIBS igev_io LABELS data)
igev_add_test(NAME io_point_cloud_test CTEST_NAME io/point_cloud_test SRCS point_cloud_test.cc
  LINK_LIBS igev_io Open3D::Open3D LABELS data)
igev_add_test(NAME io_middlebury_calib_test CTEST_NAME io/middlebury_calib_test SRCS middlebury_calib_test.cc
  LINK_LIBS igev_io LABELS data)
igev_add_test(NAME io_stereo_datasets_test CTEST_NAME io/stereo_datasets_test SRCS stereo_datasets_test.cc
  LINK_LIBS igev_io LABELS data)
igev_add_test(NAME io_multibaseline_test CTEST_NAME io/multibaseline_test SRCS multibaseline_test.cc
  LINK_LIBS igev_io LABELS data)
