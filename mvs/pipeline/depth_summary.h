// depth_summary.json, the record of a depth-estimation run, and the pieces a multi-process run
// needs to split the views and merge what the ranks did (cluster/mpi_world.h).
//
// depth_summary.json: {"weights", "iterations", "num_views", "device", "bf16", "adaptive_threshold",
// "threads" (per process), "warnings": [...], "views": [{"name", "status", "seconds",
// "iterations_run", "depth_min", "depth_max", "valid_fraction", "mean_confidence", "width",
// "height"}, ...]} with the views in the scene's problem order. While a job of several ranks runs,
// rank r keeps its own views in depth_summary.rank<r>.json; the merge writes depth_summary.json once
// and removes those files.
#pragma once

#include <map>
#include <string>
#include <vector>

#include "mvs/pipeline/depth_estimator.h"
#include "mvs/pipeline/mvs_scene.h"

namespace igev::mvs {

// The summary file of rank `rank` of `num_ranks` (depth_summary.json for a single process).
std::string DepthSummaryPath(const std::string& out_dir, int rank, int num_ranks);

// Writes the summary of `results` atomically to `path`; the views appear in the scene's problem
// order whatever the order of `results` (plus `in_progress` last, if given).
void WriteDepthSummary(const std::string& path, const MvsScene& scene, const DepthEstimatorOptions& options,
                       int threads, const std::vector<ViewDepthResult>& results,
                       const ViewDepthResult* in_progress = nullptr);

// What earlier runs recorded per view (seconds, iterations_run), from depth_summary.json and any
// per-rank summaries in `out_dir`; damaged or missing files only lose figures.
std::map<std::string, ViewDepthResult> ReadEarlierDepthFigures(const std::string& out_dir);

// Removes the per-rank summaries of `out_dir` (after the merge).
void RemoveRankDepthSummaries(const std::string& out_dir);

// Results as JSON text and back (to gather them at rank 0). Throws std::runtime_error on bad text.
std::string DepthResultsToJson(const std::vector<ViewDepthResult>& results);
std::vector<ViewDepthResult> DepthResultsFromJson(const std::string& text);

// Sorts results into the scene's problem order (results of views that are not problems go last).
void SortByProblemOrder(const MvsScene& scene, std::vector<ViewDepthResult>* results);

// Logs "depth maps: <ok> ok, <failed> failed" and returns the number of failed views.
int LogDepthResults(const std::vector<ViewDepthResult>& results);

// The cost of each problem for a balanced split: working-size pixels x views fed to the network.
std::vector<double> DepthProblemCosts(const MvsScene& scene, const DepthEstimatorOptions& options);

}  // namespace igev::mvs
