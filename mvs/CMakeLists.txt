# igev_mvs_net: the IGEV-MVS network (LibTorch + standard library only), in net.cmake.
include(${CMAKE_CURRENT_SOURCE_DIR}/net.cmake OPTIONAL)
# igev_mvs_pipeline: view selection, depth ranges, the depth-estimation controller (joins io and the network).
if(NOT IGEV_NETWORK_ONLY AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/pipeline/CMakeLists.txt)
  add_subdirectory(pipeline)
endif()
# igev_training: the C++ trainer for both networks (losses, schedules, datasets, checkpoints).
if(NOT IGEV_NETWORK_ONLY AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/training/CMakeLists.txt)
  add_subdirectory(training)
endif()
