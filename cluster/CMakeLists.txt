# igev_cluster: the MPI process group (mpi_world.h) and the cost-balanced split of views over ranks.
# Torch-free; with IGEV_WITH_MPI=OFF it builds the group of one, and everything runs in one process.
if(IGEV_WITH_MPI)
  set(IGEV_CLUSTER_WORLD mpi_world_mpi.cc)
  set(IGEV_CLUSTER_MPI MPI::MPI_C)
else()
  set(IGEV_CLUSTER_WORLD mpi_world_serial.cc)
  set(IGEV_CLUSTER_MPI)
endif()
igev_add_library(NAME igev_cluster
  SRCS mpi_world.h single_process.h work_share.cc ${IGEV_CLUSTER_WORLD}
  PRIVATE_LINK_LIBS ${IGEV_CLUSTER_MPI})
igev_add_test(NAME cluster_work_share_test CTEST_NAME cluster/work_share_test
  SRCS work_share_test.cc LINK_LIBS igev_cluster)
