# igev_fuse: depth-map fusion on a DTU-layout scan or an igev_mvs workspace.
igev_add_executable(NAME igev_fuse SRCS fuse.cc LINK_LIBS igev_fusion igev_app_common)
if(TARGET igev_mvs_scene)
  # torch-free scene loading, for --workspace (the same input as `igev_mvs fuse`).
  target_link_libraries(igev_fuse PRIVATE igev_mvs_scene)
  target_compile_definitions(igev_fuse PRIVATE IGEV_FUSE_WITH_MVS_SCENE)
endif()
