# igev_align: align a COLMAP reconstruction (and its clouds/meshes) to benchmark reference cameras.
if(TARGET igev_align)
  igev_add_executable(NAME igev_align_app SRCS align.cc LINK_LIBS igev_align igev_app_common)
  set_target_properties(igev_align_app PROPERTIES OUTPUT_NAME igev_align)
endif()
