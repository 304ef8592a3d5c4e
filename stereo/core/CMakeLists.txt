# igev_state_dict: checkpoint tensors -> torch::Tensor, strict state_dict loading, saving in the
# authors' checkpoint format. LibTorch + igev_checkpoint (std only) + igev_base.
igev_add_library(NAME igev_state_dict
  SRCS state_dict.h state_dict.cc
  PUBLIC_LINK_LIBS igev_checkpoint igev_base ${TORCH_LIBRARIES})

igev_add_test(NAME igev_core_state_dict_test CTEST_NAME core/state_dict_test
  SRCS state_dict_test.cc
  LINK_LIBS igev_state_dict)

# igev_core: LibTorch layers shared by IGEV-Stereo and IGEV-MVS (submodule, update block, feature
# backbone, resampling helpers, forward() helpers, runtime settings). LibTorch + standard library +
# igev_base + igev_state_dict only.
igev_add_library(NAME igev_core
  SRCS
    submodule.h submodule.cc
    heads.h heads.cc
    sampling.h sampling.cc
    update.h update.cc
    extractor.h extractor.cc
    forward_util.h forward_util.cc
    inference_options.h inference_options.cc
    runtime.h runtime.cc
    cpu_allocator.h cpu_allocator.cc
    module_util.h module_util.cc
    fast_ops.h fast_ops.cc
    winograd_conv.h winograd_conv.cc
  PUBLIC_LINK_LIBS igev_base ${TORCH_LIBRARIES} igev_state_dict)

igev_add_test(NAME igev_core_layers_test CTEST_NAME stereo/core/layers_test
  SRCS layers_test.cc
  LINK_LIBS igev_core)
if(TARGET DNNL::dnnl)
  # Only winograd_conv.cc includes oneDNN (see its header).
  target_link_libraries(igev_core PRIVATE DNNL::dnnl)
  target_compile_definitions(igev_core PRIVATE IGEV_HAVE_ONEDNN)
endif()
