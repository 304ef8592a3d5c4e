// World() of a build with MPI (Open MPI from Debian): MPI_COMM_WORLD when launched by mpirun,
// otherwise the group of one (mpi_world.h).
// The C API only: Open MPI's deprecated C++ bindings would need libmpi_cxx.
#define OMPI_SKIP_MPICXX 1
#define MPICH_SKIP_MPICXX 1
#include <mpi.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <memory>
#include <stdexcept>
#include <string>

#include "cluster/mpi_world.h"
#include "cluster/single_process.h"

namespace igev::cluster {
namespace {

void Check(int code, const char* what) {
  if (code == MPI_SUCCESS) return;
  char message[MPI_MAX_ERROR_STRING];
  int length = 0;
  MPI_Error_string(code, message, &length);
  throw std::runtime_error(std::string(what) + " failed: " + std::string(message, length));
}

bool LaunchedByMpi() {
  for (const char* name : {"OMPI_COMM_WORLD_SIZE", "PMIX_RANK", "PMI_SIZE"}) {
    if (std::getenv(name) != nullptr) return true;
  }
  return false;
}

class MpiWorld final : public ProcessGroup {
 public:
  MpiWorld() {
    int provided = 0;
    // FUNNELED: only the main thread calls MPI; OpenMP/LibTorch threads run beside it.
    Check(MPI_Init_thread(nullptr, nullptr, MPI_THREAD_FUNNELED, &provided), "MPI_Init_thread");
    Check(MPI_Comm_rank(MPI_COMM_WORLD, &rank_), "MPI_Comm_rank");
    Check(MPI_Comm_size(MPI_COMM_WORLD, &size_), "MPI_Comm_size");
    std::atexit([] {
      int finalized = 0;
      MPI_Finalized(&finalized);
      if (!finalized) MPI_Finalize();
    });
  }
  int rank() const override { return rank_; }
  int size() const override { return size_; }
  void Barrier() override { Check(MPI_Barrier(MPI_COMM_WORLD), "MPI_Barrier"); }

  std::vector<std::string> GatherStrings(const std::string& mine, int root) override {
    if (mine.size() > static_cast<size_t>(std::numeric_limits<int>::max())) {
      Abort(EXIT_FAILURE, "rank " + std::to_string(rank_) + " has " + std::to_string(mine.size()) +
                              " bytes to gather, more than MPI's 2 GiB per message");
    }
    int length = static_cast<int>(mine.size());
    std::vector<int> lengths(rank_ == root ? size_ : 0);
    Check(MPI_Gather(&length, 1, MPI_INT, lengths.data(), 1, MPI_INT, root, MPI_COMM_WORLD), "MPI_Gather");
    std::vector<int> offsets(lengths.size(), 0);
    std::string all;
    if (rank_ == root) {
      // MPI counts and displacements are ints: one gather carries at most 2 GiB in all.
      int64_t total = 0;
      for (int l : lengths) total += l;
      if (total > std::numeric_limits<int>::max()) {
        Abort(EXIT_FAILURE, "gathering " + std::to_string(total) + " bytes at rank " + std::to_string(root) +
                                " exceeds MPI's 2 GiB per gather (a fused cloud of more than about 80 million points)");
      }
      for (size_t r = 1; r < lengths.size(); ++r) offsets[r] = offsets[r - 1] + lengths[r - 1];
      all.resize(static_cast<size_t>(total));
    }
    Check(MPI_Gatherv(mine.data(), length, MPI_CHAR, all.data(), lengths.data(), offsets.data(), MPI_CHAR, root,
                      MPI_COMM_WORLD),
          "MPI_Gatherv");
    std::vector<std::string> strings;
    for (size_t r = 0; r < lengths.size(); ++r) strings.push_back(all.substr(offsets[r], lengths[r]));
    return strings;
  }

  void AllreduceSum(std::vector<int64_t>* values) override { Allreduce(values, MPI_SUM); }
  void AllreduceMax(std::vector<int64_t>* values) override { Allreduce(values, MPI_MAX); }

  std::string Broadcast(const std::string& value, int root) override {
    int length = static_cast<int>(value.size());
    Check(MPI_Bcast(&length, 1, MPI_INT, root, MPI_COMM_WORLD), "MPI_Bcast");
    std::string out = rank_ == root ? value : std::string(length, '\0');
    Check(MPI_Bcast(out.data(), length, MPI_CHAR, root, MPI_COMM_WORLD), "MPI_Bcast");
    return out;
  }

  [[noreturn]] void Abort(int exit_code) override {
    MPI_Abort(MPI_COMM_WORLD, exit_code);
    std::exit(exit_code);
  }
  // The others wait in the collective, so an exception here would hang the job: say why and end it.
  [[noreturn]] void Abort(int exit_code, const std::string& why) {
    std::fprintf(stderr, "igev: rank %d: %s\n", rank_, why.c_str());
    Abort(exit_code);
  }

 private:
  static void Allreduce(std::vector<int64_t>* values, MPI_Op op) {
    Check(MPI_Allreduce(MPI_IN_PLACE, values->data(), static_cast<int>(values->size()), MPI_INT64_T, op,
                        MPI_COMM_WORLD),
          "MPI_Allreduce");
  }

  int rank_ = 0;
  int size_ = 1;
};

}  // namespace

ProcessGroup& World() {
  static std::unique_ptr<ProcessGroup> group = LaunchedByMpi() ? std::unique_ptr<ProcessGroup>(new MpiWorld())
                                                               : std::unique_ptr<ProcessGroup>(new SingleProcess());
  return *group;
}

bool BuiltWithMpi() { return true; }

}  // namespace igev::cluster
