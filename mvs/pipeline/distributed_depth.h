// Depth estimation over every rank of the job (cluster/mpi_world.h): `mpirun -n N igev_mvs depth`
// runs one process per rank, each with its own threads, on the views AssignByCost gives it
// (balanced by working-size pixels x views); rank 0 merges the per-rank summaries into
// depth_summary.json. Every view's outputs are what a one-process run with the same threads per
// process writes (views are independent), and a rerun resumes as a one-process run does, whatever
// the number of ranks. With a group of one it is RunDepthEstimation.
#pragma once

#include <string>
#include <vector>

#include "cluster/mpi_world.h"
#include "mvs/pipeline/depth_estimator.h"

namespace igev::mvs {

// Returns, on rank 0, the results of every view in problem order; on the others, their own.
std::vector<ViewDepthResult> RunDepthEstimationOnAllRanks(const MvsScene& scene, const std::string& out_dir,
                                                          const DepthEstimatorOptions& options,
                                                          cluster::ProcessGroup& group);

}  // namespace igev::mvs
