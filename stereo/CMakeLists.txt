add_subdirectory(core)

# igev_stereo_net: the IGEV-Stereo network (LibTorch + standard library + igev_core only).
igev_add_library(NAME igev_stereo_net
  SRCS
    stereo_modules.h stereo_modules.cc
    igev_stereo.h igev_stereo.cc
  PUBLIC_LINK_LIBS igev_core)

igev_add_test(NAME igev_stereo_modules_test CTEST_NAME stereo/stereo_modules_test
  SRCS stereo_modules_test.cc
  LINK_LIBS igev_stereo_net)

igev_add_test(NAME igev_stereo_test CTEST_NAME stereo/igev_stereo_test
  SRCS igev_stereo_test.cc
  LINK_LIBS igev_stereo_net igev_state_dict
  LABELS data)

igev_add_test(NAME igev_stereo_shipped_model_test CTEST_NAME stereo/shipped_model_test
  SRCS shipped_model_test.cc
  LINK_LIBS igev_stereo_net igev_state_dict igev_checkpoint)

if(NOT IGEV_NETWORK_ONLY)
  # igev_stereo_matcher: the stereo controller (a rectified pair in, a disparity map out), the
  # calibration / depth / point-cloud helpers and RunStereo (the igev_stereo command), joining the
  # network and igev_io; torch stays out of its headers.
  igev_add_library(NAME igev_stereo_matcher
    SRCS
      stereo_matcher.h stereo_matcher.cc
      stereo_calib.h stereo_calib.cc
      stereo_runner.h stereo_runner.cc
    PUBLIC_LINK_LIBS igev_io igev_base
    PRIVATE_LINK_LIBS igev_stereo_net igev_state_dict igev_checkpoint)
  igev_add_test(NAME igev_stereo_matcher_test CTEST_NAME stereo/stereo_matcher_test
    SRCS stereo_matcher_test.cc
    LINK_LIBS igev_stereo_matcher igev_stereo_net igev_state_dict
    LABELS data)
  # igev_stereo_training: the IGEV-Stereo training task and its data sets.
  add_subdirectory(training)
endif()
