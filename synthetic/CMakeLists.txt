# igev_synthetic: procedural scenes rendered by ray casting with exact ground truth, and the writers of
# the training / test / demo sets (DTU and Scene Flow layouts). No LibTorch.
# Ray casting uses Embree 3 directly (renderer.cc, embree_api.h): Open3D's RaycastingScene finds no hits
# with Debian's ray-mask-enabled Embree. libembree3-3 comes with libopen3d-dev; libembree-dev (headers)
# is optional: without it embree_api.h declares the few functions used.
find_library(IGEV_EMBREE3_LIBRARY NAMES embree3 libembree3.so.3 REQUIRED)
igev_add_library(NAME igev_synthetic
  SRCS
    random.h
    texture.h texture.cc
    shapes.h shapes.cc
    scene.h scene.cc
    camera.h camera.cc
    renderer.h renderer.cc embree_api.h
    camera_effects.h camera_effects.cc
    ground_truth.h ground_truth.cc
    dataset_util.h dataset_util.cc
    datasets.h mvs_dataset.cc stereo_dataset.cc demo_scene.cc
    fusion_bench_scene.h fusion_bench_scene.cc
  PUBLIC_LINK_LIBS igev_io igev_base Eigen3::Eigen ${OpenCV_LIBS}
  PRIVATE_LINK_LIBS ${IGEV_EMBREE3_LIBRARY})

foreach(name renderer warp stereo datasets)
  igev_add_test(NAME synthetic_${name}_test CTEST_NAME synthetic/${name}_test SRCS ${name}_test.cc
    LINK_LIBS igev_synthetic)
endforeach()
