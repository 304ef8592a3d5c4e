# igev_mesh: screened Poisson meshing of a point cloud with density trimming.
igev_add_executable(NAME igev_mesh SRCS mesh.cc LINK_LIBS igev_fusion igev_app_common)
