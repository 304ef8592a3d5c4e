# igev_mvs_net: the IGEV-MVS network (LibTorch + standard library + igev_core only).
igev_add_library(NAME igev_mvs_net
  SRCS
    mvs_modules.h mvs_modules.cc
    igev_mvs.h igev_mvs.cc
  PUBLIC_LINK_LIBS igev_core)

igev_add_test(NAME igev_mvs_modules_test CTEST_NAME mvs/mvs_modules_test
  SRCS mvs_modules_test.cc
  LINK_LIBS igev_mvs_net)

igev_add_test(NAME igev_mvs_structure_test CTEST_NAME mvs/igev_mvs_structure_test
  SRCS igev_mvs_structure_test.cc
  LINK_LIBS igev_mvs_net)

igev_add_test(NAME igev_mvs_test CTEST_NAME mvs/igev_mvs_test
  SRCS igev_mvs_test.cc
  LINK_LIBS igev_mvs_net igev_state_dict
  LABELS data)

igev_add_test(NAME igev_mvs_shipped_model_test CTEST_NAME mvs/shipped_model_test
  SRCS shipped_model_test.cc
  LINK_LIBS igev_mvs_net igev_state_dict)

if(NOT IGEV_NETWORK_ONLY)
  # igev_mvs_pipeline: view selection, depth ranges, the depth-estimation controller, the whole job
  # (joins io, fusion and the network).
  add_subdirectory(pipeline)
  # igev_mvs_training: the IGEV-MVS training task and the DTU training layout.
  add_subdirectory(training)
endif()
