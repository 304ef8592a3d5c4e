# igev_eval (DTU point-cloud protocol, stereo metrics) is defined in eval.cmake.
include(${CMAKE_CURRENT_SOURCE_DIR}/eval.cmake OPTIONAL)

# igev_align: Sim(3) alignment of reconstructions to reference cameras (Ceres).
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/alignment/CMakeLists.txt)
  add_subdirectory(alignment)
endif()
