add_subdirectory(base)
add_subdirectory(checkpoint)
if(IGEV_NETWORK_ONLY)
  return()
endif()

# igev_io: readers and writers of every file format the pipeline touches (no LibTorch).
include(${CMAKE_CURRENT_SOURCE_DIR}/io.cmake OPTIONAL)

# igev_synthetic: procedural scenes rendered with exact ground truth (training data, demo, tests).
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/synthetic/CMakeLists.txt)
  add_subdirectory(synthetic)
endif()
