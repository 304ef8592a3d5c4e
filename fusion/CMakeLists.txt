# igev_fusion: depth-map fusion and meshing (no LibTorch), in fusion.cmake.
include(${CMAKE_CURRENT_SOURCE_DIR}/fusion.cmake OPTIONAL)
