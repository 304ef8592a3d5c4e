# igev_io: readers and writers of every file format the pipeline touches (no LibTorch).
# Open3D stays PRIVATE: its headers are only included by point_cloud.cc.
igev_add_library(NAME igev_io
  SRCS
    colmap_model.h colmap_model.cc colmap_model_text.cc
    mvsnet_io.h mvsnet_io.cc
    depth_io.h depth_io.cc
    image_io.h image_io.cc
    point_cloud.h point_cloud.cc
  PUBLIC_LINK_LIBS igev_base Eigen3::Eigen ${OpenCV_LIBS}
  PRIVATE_LINK_LIBS Open3D::Open3D)
target_include_directories(igev_io PUBLIC ${OpenCV_INCLUDE_DIRS})

