# igev_stereo_net: the IGEV-Stereo network (LibTorch + standard library + igev_core only).
igev_add_library(NAME igev_stereo_net
  SRCS
    stereo_modules.h stereo_modules.cc
    igev_stereo.h igev_stereo.cc
  PUBLIC_LINK_LIBS igev_core)
