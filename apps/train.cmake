# igev_train: the C++ trainer of IGEV-MVS / IGEV-Stereo and the checkpoint exporter (mvs/training).
if(TARGET igev_training)
  igev_add_executable(NAME igev_train SRCS train.cc LINK_LIBS igev_training igev_app_common)
endif()
