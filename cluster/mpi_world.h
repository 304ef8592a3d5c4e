// The process group a job runs in: MPI_COMM_WORLD when the program was started by an MPI launcher
// (mpirun / srun with Open MPI's PMIx), otherwise a group of one. Views are independent work, so the
// only collective operations the pipeline needs are the few below: a barrier, gathering strings at
// rank 0 (per-view results as JSON), summing (or taking the maximum of) integer vectors over all
// ranks (fusion's survivor counts) and broadcasting a string from rank 0.
//
// MPI is initialised on the first call to World() only when the launcher's environment says so
// (OMPI_COMM_WORLD_SIZE, PMIX_RANK or PMI_SIZE); a plain run never touches MPI, so it behaves
// exactly as a build without MPI. Built without MPI (IGEV_WITH_MPI=OFF), World() is always the
// group of one. MPI is finalised at process exit.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace igev::cluster {

class ProcessGroup {
 public:
  virtual ~ProcessGroup() = default;
  virtual int rank() const = 0;
  virtual int size() const = 0;
  virtual void Barrier() = 0;
  // Every rank passes its string; rank `root` gets all of them in rank order, the others an empty vector.
  virtual std::vector<std::string> GatherStrings(const std::string& mine, int root) = 0;
  // Element-wise sum over all ranks, in place; every rank passes a vector of the same length.
  virtual void AllreduceSum(std::vector<int64_t>* values) = 0;
  // Element-wise maximum over all ranks, in place.
  virtual void AllreduceMax(std::vector<int64_t>* values) = 0;
  // Rank `root`'s string, on every rank.
  virtual std::string Broadcast(const std::string& value, int root) = 0;
  // Ends the whole job with this exit code (MPI_Abort), so that the other ranks do not wait forever
  // for a rank that cannot go on.
  [[noreturn]] virtual void Abort(int exit_code) = 0;
};

// The group of this process (see above). Thread-compatible: call it from the main thread.
ProcessGroup& World();

// True when this build has MPI (IGEV_WITH_MPI).
bool BuiltWithMpi();

// Deterministic split of independent jobs over ranks, balanced by cost: jobs in order of falling
// cost (ties: lower index first) each go to the rank with the least total cost so far (ties: lower
// rank), the longest-processing-time rule. Returns the owning rank of each job. The same inputs give
// the same split on every rank, so no communication is needed to agree on it.
std::vector<int> AssignByCost(const std::vector<double>& costs, int num_ranks);

}  // namespace igev::cluster
