// The process group of one (mpi_world.h), shared by the builds with and without MPI.
#pragma once

#include <cstdlib>

#include "cluster/mpi_world.h"

namespace igev::cluster {

class SingleProcess final : public ProcessGroup {
 public:
  int rank() const override { return 0; }
  int size() const override { return 1; }
  void Barrier() override {}
  std::vector<std::string> GatherStrings(const std::string& mine, int) override { return {mine}; }
  void AllreduceSum(std::vector<int64_t>*) override {}
  void AllreduceMax(std::vector<int64_t>*) override {}
  std::string Broadcast(const std::string& value, int) override { return value; }
  [[noreturn]] void Abort(int exit_code) override { std::exit(exit_code); }
};

}  // namespace igev::cluster
