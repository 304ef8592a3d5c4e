# One executable per command; each command parses flags (CLI11) into an Options struct and calls one
# library entry point. Each app's owner keeps its block in its own <app>.cmake fragment.
find_path(CLI11_INCLUDE_DIR CLI/CLI.hpp REQUIRED)
add_library(igev_app_common INTERFACE)
target_include_directories(igev_app_common INTERFACE ${CLI11_INCLUDE_DIR})

foreach(fragment eval_dtu fuse mesh mvs stereo align synth train bench eval_stereo)
  include(${CMAKE_CURRENT_SOURCE_DIR}/${fragment}.cmake OPTIONAL)
endforeach()
