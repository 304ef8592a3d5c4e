#include "mvs/pipeline/distributed_depth.h"

#include <algorithm>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>

#include "io/base/logging.h"
#include "mvs/pipeline/depth_summary.h"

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
  std::map<std::string, size_t> order;
  for (size_t i = 0; i < scene.problems.size(); ++i) order.emplace(scene.views[scene.problems[i].ref].name, i);
  std::stable_sort(all.begin(), all.end(), [&](const ViewDepthResult& a, const ViewDepthResult& b) {
    return order.at(a.name) < order.at(b.name);
  });
  // The thread count per process, as rank 0's own summary recorded it.
  int threads = options.num_threads;
  {
    std::ifstream in(DepthSummaryPath(out_dir, 0, share.num_ranks));
    const nlohmann::json rank0 = nlohmann::json::parse(in, nullptr, /*allow_exceptions=*/false);
    if (rank0.is_object() && rank0.contains("threads") && rank0["threads"].is_number_integer()) {
      threads = rank0["threads"].get<int>();
    }
  }
  WriteDepthSummary(DepthSummaryPath(out_dir, 0, 1), scene, options, threads, all);
  RemoveRankDepthSummaries(out_dir);
  return all;
}

}  // namespace igev::mvs
