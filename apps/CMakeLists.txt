# One executable per command; each command parses flags (CLI11) into an Options struct and calls one
# library entry point. Each app's owner keeps its block in its own <app>.cmake fragment.
find_path(CLI11_INCLUDE_DIR CLI/CLI.hpp REQUIRED)
add_library(igev_app_common INTERFACE)
target_include_directories(igev_app_common INTERFACE ${CLI11_INCLUDE_DIR})

# Default-model lookup (data/models, or $IGEV_MODEL_DIR) and benchmark helpers shared by the apps.
igev_add_library(NAME igev_app_util SRCS app_util.h app_util.cc bench_util.h bench_util.cc PUBLIC_LINK_LIBS igev_base)
target_compile_definitions(igev_app_util PRIVATE IGEV_DEFAULT_MODEL_DIR="${PROJECT_SOURCE_DIR}/data/models")
target_link_libraries(igev_app_common INTERFACE igev_app_util)

foreach(fragment eval_dtu eval_cloud fuse mesh mvs stereo align synth train bench bench_stereo eval_stereo eval_mvs bench_fusion report)
  include(${CMAKE_CURRENT_SOURCE_DIR}/${fragment}.cmake OPTIONAL)
endforeach()
