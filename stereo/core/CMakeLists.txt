# Two owners, two fragments:
#   state_dict.cmake -> igev_state_dict: checkpoint tensors -> torch::Tensor, strict state_dict loading.
#   layers.cmake     -> igev_core: LibTorch layers shared by IGEV-Stereo and IGEV-MVS (links igev_state_dict).
include(${CMAKE_CURRENT_SOURCE_DIR}/state_dict.cmake OPTIONAL)
include(${CMAKE_CURRENT_SOURCE_DIR}/layers.cmake OPTIONAL)
