#include "mvs/pipeline/distributed_depth.h"

#include <algorithm>

#include "io/base/logging.h"
#include "mvs/pipeline/depth_summary.h"
#include "stereo/core/runtime.h"

namespace igev::mvs {

std::vector<ViewDepthResult> RunDepthEstimationOnAllRanks(const MvsScene& scene, const std::string& out_dir,
                                                          const DepthEstimatorOptions& options,
                                                          cluster::ProcessGroup& group) {
  if (group.size() == 1) return RunDepthEstimation(scene, out_dir, options);
  DepthWorkShare share;
  share.rank = group.rank();
  share.num_ranks = group.size();
  share.owner = cluster::AssignByCost(DepthProblemCosts(scene, options), group.size());
  share.barrier = [&group] { group.Barrier(); };
  const int mine = static_cast<int>(std::count(share.owner.begin(), share.owner.end(), share.rank));
  LOG_INFO << "rank " << share.rank << " of " << share.num_ranks << ": " << mine << " of " << scene.problems.size()
           << " views";
  const std::vector<ViewDepthResult> own = RunDepthEstimation(scene, out_dir, options, share);

  const std::vector<std::string> gathered = group.GatherStrings(DepthResultsToJson(own), 0);
  if (share.rank != 0) return own;
  std::vector<ViewDepthResult> all;
  for (const std::string& text : gathered) {
    for (ViewDepthResult& r : DepthResultsFromJson(text)) all.push_back(std::move(r));
  }
  SortByProblemOrder(scene, &all);
  // The thread count per process that RunDepthEstimation set (setting it again changes nothing).
  const int threads = core::SetNumThreads(options.num_threads);
  WriteDepthSummary(DepthSummaryPath(out_dir, 0, 1), scene, options, threads, all);
  RemoveRankDepthSummaries(out_dir);
  return all;
}

}  // namespace igev::mvs
