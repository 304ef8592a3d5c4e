igev_add_executable(NAME igev_mvs SRCS mvs.cc
  LINK_LIBS igev_mvs_pipeline igev_mvs_scene igev_fusion igev_checkpoint igev_report igev_app_common)
