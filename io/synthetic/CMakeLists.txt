# igev_synthetic: procedural scenes rendered by ray casting with exact ground truth, and the writers of
# the training / test / demo sets (DTU and Scene Flow layouts). No LibTorch. Open3D stays inside .cc files.
igev_add_library(NAME igev_synthetic
  SRCS
    random.h random.cc
    texture.h texture.cc
    shapes.h shapes.cc
    scene.h scene.cc
    camera.h camera.cc
    renderer.h renderer.cc
    camera_effects.h camera_effects.cc
  PUBLIC_LINK_LIBS igev_io igev_base Eigen3::Eigen ${OpenCV_LIBS}
  PRIVATE_LINK_LIBS Open3D::Open3D)
