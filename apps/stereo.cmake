# igev_stereo: rectified pairs -> disparity PFM / 16-bit PNG / colour PNG, depth and point clouds.
if(TARGET igev_stereo_matcher)
  igev_add_executable(NAME igev_stereo SRCS stereo.cc
    LINK_LIBS igev_stereo_matcher igev_app_common)
endif()
