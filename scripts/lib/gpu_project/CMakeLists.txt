# The build of scripts/gpu_check.sh: the network libraries, their parity tests and the two
# benchmarks (igev_bench, igev_bench_stereo) against another LibTorch (the CUDA one of a pip
# PyTorch), on a machine that has nothing else installed: no OpenCV, Open3D, COLMAP, GoogleTest,
# nlohmann-json or CLI11. It adds the repository root as a subdirectory in network-only mode
# (IGEV_NETWORK_ONLY=ON, which leaves apps/ out) and then defines what the benchmarks need beside
# the networks, so nothing at the top level changes for the normal build.
#
#   cmake -S scripts/lib/gpu_project -B BUILD -G Ninja -DTorch_DIR=... \
#         [-DIGEV_GTEST_SOURCE_DIR=googletest/googletest] [-DIGEV_EXTRA_INCLUDE_DIR=DIR] \
#         [-DIGEV_TORCH_CXX11_ABI=0|1] [-DIGEV_TORCH_CXX_STANDARD=20]
#
# IGEV_GTEST_SOURCE_DIR: GoogleTest's googletest/ source folder (Debian: /usr/src/googletest/googletest),
#   compiled here as one library when no installed GTest is wanted (the GPU machine has none).
# IGEV_EXTRA_INCLUDE_DIR: a folder holding CLI/CLI.hpp and nlohmann/json.hpp (header-only; copied
#   from this machine's /usr/include by gpu_check.sh --prepare), searched before the system's.
# IGEV_TORCH_CXX11_ABI: the _GLIBCXX_USE_CXX11_ABI of the LibTorch (torch.compiled_with_cxx11_abi()),
#   applied to every target, the standard-library-only ones included (they share std::string with torch).
# IGEV_TORCH_CXX_STANDARD: raise the C++ standard of everything linking torch (LibTorch 2.x headers
#   newer than some version refuse C++17: "C++20 or later compatible compiler is required").
cmake_minimum_required(VERSION 3.18)
project(igev_gpu_check C CXX)

get_filename_component(IGEV_ROOT "${CMAKE_CURRENT_SOURCE_DIR}/../../.." ABSOLUTE)
set(IGEV_NETWORK_ONLY ON CACHE BOOL "network libraries only" FORCE)
# A pip LibTorch bundles its own oneDNN; Debian's (libdnnl-dev) is not there and would not match.
set(IGEV_WITH_ONEDNN OFF CACHE BOOL "Winograd update block through Debian's oneDNN" FORCE)
set(IGEV_GTEST_SOURCE_DIR "" CACHE PATH "GoogleTest's googletest/ source folder (empty: an installed GTest)")
set(IGEV_EXTRA_INCLUDE_DIR "" CACHE PATH "Folder with CLI/CLI.hpp and nlohmann/json.hpp")
set(IGEV_TORCH_CXX11_ABI "" CACHE STRING "_GLIBCXX_USE_CXX11_ABI of the LibTorch (empty: the compiler's default)")
set(IGEV_TORCH_CXX_STANDARD "" CACHE STRING "C++ standard that the LibTorch headers need (empty: the project's 17)")

if(NOT IGEV_TORCH_CXX11_ABI STREQUAL "")
  add_compile_definitions(_GLIBCXX_USE_CXX11_ABI=${IGEV_TORCH_CXX11_ABI})
endif()

find_package(Threads REQUIRED)
# Found here first so that its target can be given the C++ standard before the project uses it; the
# root's own find_package(Torch REQUIRED) then finds the same targets.
find_package(Torch REQUIRED)
if(NOT IGEV_TORCH_CXX_STANDARD STREQUAL "")
  foreach(t torch torch_library)
    if(TARGET ${t})
      set_property(TARGET ${t} APPEND PROPERTY INTERFACE_COMPILE_FEATURES cxx_std_${IGEV_TORCH_CXX_STANDARD})
    endif()
  endforeach()
endif()
message(STATUS "gpu_project: Torch ${Torch_VERSION} (TORCH_LIBRARIES: ${TORCH_LIBRARIES})")

# GoogleTest from source: one static library, GTest::gtest, and a FindGTest shim (cmake/) so that
# the root's find_package(GTest REQUIRED) accepts it.
if(IGEV_GTEST_SOURCE_DIR)
  if(NOT EXISTS "${IGEV_GTEST_SOURCE_DIR}/src/gtest-all.cc")
    message(FATAL_ERROR "IGEV_GTEST_SOURCE_DIR=${IGEV_GTEST_SOURCE_DIR} has no src/gtest-all.cc")
  endif()
  add_library(igev_gtest STATIC "${IGEV_GTEST_SOURCE_DIR}/src/gtest-all.cc")
  target_include_directories(igev_gtest SYSTEM PUBLIC "${IGEV_GTEST_SOURCE_DIR}/include"
                             PRIVATE "${IGEV_GTEST_SOURCE_DIR}")
  target_link_libraries(igev_gtest PUBLIC Threads::Threads)
  add_library(GTest::gtest ALIAS igev_gtest)
  list(PREPEND CMAKE_MODULE_PATH "${CMAKE_CURRENT_SOURCE_DIR}/cmake")
endif()

add_subdirectory("${IGEV_ROOT}" igev)

# ---- What apps/CMakeLists.txt defines for the benchmarks, without the rest of apps/.
find_path(CLI11_INCLUDE_DIR CLI/CLI.hpp HINTS "${IGEV_EXTRA_INCLUDE_DIR}" REQUIRED)
if(NOT TARGET nlohmann_json::nlohmann_json)
  find_package(nlohmann_json 3 QUIET)
endif()
if(NOT TARGET nlohmann_json::nlohmann_json)
  find_path(NLOHMANN_JSON_INCLUDE_DIR nlohmann/json.hpp HINTS "${IGEV_EXTRA_INCLUDE_DIR}" REQUIRED)
  add_library(nlohmann_json::nlohmann_json INTERFACE IMPORTED)
  set_target_properties(nlohmann_json::nlohmann_json PROPERTIES INTERFACE_INCLUDE_DIRECTORIES
                        "${NLOHMANN_JSON_INCLUDE_DIR}")
endif()
add_library(igev_app_common INTERFACE)
target_include_directories(igev_app_common INTERFACE "${CLI11_INCLUDE_DIR}")
add_library(igev_app_util STATIC "${IGEV_ROOT}/apps/app_util.cc" "${IGEV_ROOT}/apps/bench_util.cc")
target_include_directories(igev_app_util PUBLIC "${IGEV_ROOT}")
target_link_libraries(igev_app_util PUBLIC igev_base)
target_compile_definitions(igev_app_util PRIVATE IGEV_DEFAULT_MODEL_DIR="${IGEV_ROOT}/data/models")
target_link_libraries(igev_app_common INTERFACE igev_app_util)
# The fragments name their sources by their own folder, so they work from here too.
include("${IGEV_ROOT}/apps/bench.cmake")
include("${IGEV_ROOT}/apps/bench_stereo.cmake")
