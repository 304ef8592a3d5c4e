add_subdirectory(core)
# igev_stereo_net (the IGEV-Stereo network) and igev_stereo_matcher (the pair -> disparity
# controller) in net.cmake.
include(${CMAKE_CURRENT_SOURCE_DIR}/net.cmake OPTIONAL)
