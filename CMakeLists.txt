# IGEV-MVS / IGEV-Stereo in C++ (LibTorch) with a CPU-capable reconstruction pipeline.
#
# Library graph (dependencies point one way):
#   igev_base (io/base, std only) <- igev_checkpoint (io/checkpoint, std only)
#   igev_base <- igev_io (io/, OpenCV, Eigen, Open3D)      <- igev_fusion (fusion/) <- igev_eval (eval/)
#   igev_io <- igev_synthetic (synthetic/, Embree through Open3D): rendered scenes with ground truth
#   igev_checkpoint <- igev_core (stereo/core, LibTorch)   <- igev_stereo_net (stereo/), igev_mvs_net (mvs/)
#   pipelines (mvs/pipeline, stereo/app) join the two worlds; apps/ link everything.
#   igev_cluster (cluster/, MPI or a group of one, std only) <- apps/.
# The network libraries (core, stereo_net, mvs_net) depend only on LibTorch and the standard library,
# so `cmake -DIGEV_NETWORK_ONLY=ON -DTorch_DIR=...` builds them alone against another LibTorch (e.g. CUDA).
cmake_minimum_required(VERSION 3.18)
# C is enabled because PCL's CMake config pulls VTK, whose targets name MPI::MPI_C.
project(igev_mvs_cpp C CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(TESTS_ENABLED "Build the GoogleTest suites" ON)
option(IGEV_NETWORK_ONLY "Build only the LibTorch network libraries (and their tests)" OFF)
option(WERROR_ENABLED "Treat warnings as errors" OFF)
option(ASAN_ENABLED "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(IGEV_WITH_MPI "Spread depth estimation and fusion over the ranks of an MPI job (Debian: libopenmpi-dev, openmpi-bin); off: one process" ON)
option(IGEV_WITH_ONEDNN "Run the update block's 3x3 convolutions on oneDNN's Winograd kernel on CPU (Debian: libdnnl-dev, the oneDNN that Debian's LibTorch links); turn off when building against a LibTorch that bundles its own oneDNN" ON)

set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
add_compile_options(-Wall -Wextra -Wno-unused-parameter)
if(WERROR_ENABLED)
  add_compile_options(-Werror)
endif()
if(ASAN_ENABLED)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

include(cmake/igev_helpers.cmake)
include_directories(${PROJECT_SOURCE_DIR})

find_package(Threads REQUIRED)
find_package(Torch REQUIRED)
if(IGEV_WITH_ONEDNN)
  # Debian's dnnl-config.cmake does find_package(OpenCL REQUIRED) (the library is built with its GPU
  # runtime), which aborts the configure when ocl-icd-opencl-dev (only Recommended by libdnnl-dev)
  # is missing; look for OpenCL first so that case degrades to the LibTorch convolutions instead.
  find_package(OpenCL QUIET)
  if(OpenCL_FOUND)
    find_package(dnnl CONFIG QUIET)
  endif()
  if(dnnl_FOUND)
    message(STATUS "oneDNN ${dnnl_VERSION}: Winograd update-block convolutions on CPU")
  elseif(NOT OpenCL_FOUND)
    message(STATUS "OpenCL headers not found (ocl-icd-opencl-dev), which Debian's oneDNN CMake config "
                   "requires: the update block's convolutions stay on LibTorch's")
  else()
    message(STATUS "oneDNN not found (libdnnl-dev): the update block's convolutions stay on LibTorch's")
  endif()
endif()
if(NOT IGEV_NETWORK_ONLY)
  find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs calib3d)
  find_package(Eigen3 3.3 REQUIRED NO_MODULE)
  find_package(Open3D REQUIRED)
  find_package(nlohmann_json 3 REQUIRED)
  find_package(Ceres REQUIRED)
  find_library(MATIO_LIBRARY NAMES matio REQUIRED)
  find_path(MATIO_INCLUDE_DIR NAMES matio.h REQUIRED)
  if(IGEV_WITH_MPI)
    find_package(MPI COMPONENTS C)
    if(NOT MPI_C_FOUND)
      message(FATAL_ERROR "MPI not found: install libopenmpi-dev (scripts/install_deps.sh) or configure with -DIGEV_WITH_MPI=OFF")
    endif()
  endif()
endif()
if(TESTS_ENABLED)
  enable_testing()
  find_package(GTest REQUIRED)
endif()

add_subdirectory(io)
if(NOT IGEV_NETWORK_ONLY)
  # igev_synthetic: procedural scenes rendered with exact ground truth (training data, demo, tests).
  add_subdirectory(synthetic)
  # igev_training: the generic training loop; the networks' tasks are in stereo/training and mvs/training.
  add_subdirectory(training)
endif()
add_subdirectory(stereo)
add_subdirectory(mvs)
if(NOT IGEV_NETWORK_ONLY)
  add_subdirectory(fusion)
  add_subdirectory(eval)
  # igev_cluster: MPI process group (torch-free); apps spread views over its ranks.
  add_subdirectory(cluster)
  # igev_report: report.html of a workspace or an evaluation (torch-free); before apps, which call it.
  add_subdirectory(report)
  add_subdirectory(apps)
endif()
if(TESTS_ENABLED)
  add_subdirectory(tests)
endif()
