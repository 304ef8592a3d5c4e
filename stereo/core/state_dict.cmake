# igev_state_dict: checkpoint tensors -> torch::Tensor, strict state_dict loading, saving in the
# authors' checkpoint format. LibTorch + igev_checkpoint (std only) + igev_base.
igev_add_library(NAME igev_state_dict
  SRCS state_dict.h state_dict.cc
  PUBLIC_LINK_LIBS igev_checkpoint igev_base ${TORCH_LIBRARIES})

igev_add_test(NAME igev_core_state_dict_test CTEST_NAME core/state_dict_test
  SRCS state_dict_test.cc
  LINK_LIBS igev_state_dict)
