// World() of a build without MPI: always the group of one process.
#include "cluster/mpi_world.h"
#include "cluster/single_process.h"

namespace igev::cluster {
ProcessGroup& World() {
  static SingleProcess group;
  return group;
}

bool BuiltWithMpi() { return false; }

}  // namespace igev::cluster
