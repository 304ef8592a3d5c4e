# igev_mvs_net: the IGEV-MVS network (LibTorch + standard library only), in net.cmake.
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

if(TARGET igev_state_dict)
  igev_add_test(NAME igev_mvs_test CTEST_NAME mvs/igev_mvs_test
    SRCS igev_mvs_test.cc
    LINK_LIBS igev_mvs_net igev_state_dict
    LABELS data)
  igev_add_test(NAME igev_mvs_shipped_model_test CTEST_NAME mvs/shipped_model_test
    SRCS shipped_model_test.cc
    LINK_LIBS igev_mvs_net igev_state_dict)
endif()
# igev_mvs_pipeline: view selection, depth ranges, the depth-estimation controller (joins io and the network).
if(NOT IGEV_NETWORK_ONLY AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/pipeline/CMakeLists.txt)
  add_subdirectory(pipeline)
endif()
# igev_training: the C++ trainer for both networks (losses, schedules, datasets, checkpoints).
if(NOT IGEV_NETWORK_ONLY AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/training/CMakeLists.txt)
  add_subdirectory(training)
endif()
