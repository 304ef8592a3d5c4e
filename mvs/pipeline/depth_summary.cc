#include "mvs/pipeline/depth_summary.h"

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <stdexcept>

#include "io/base/file_util.h"
#include "io/base/logging.h"

namespace igev::mvs {
namespace {

nlohmann::json ToJson(const ViewDepthResult& r) {
  return {{"name", r.name},
          {"status", r.status},
          {"seconds", r.seconds},
          {"iterations_run", r.iterations_run},
          {"depth_min", r.depth_min},
          {"depth_max", r.depth_max},
          {"valid_fraction", r.valid_fraction},
          {"mean_confidence", r.mean_confidence},
          {"width", r.width},
          {"height", r.height}};
}

ViewDepthResult FromJson(const nlohmann::json& v) {
  ViewDepthResult r;
  r.name = v.at("name").get<std::string>();
  r.status = v.at("status").get<std::string>();
  r.seconds = v.at("seconds").get<double>();
  r.iterations_run = v.at("iterations_run").get<int>();
  r.depth_min = v.at("depth_min").get<double>();
  r.depth_max = v.at("depth_max").get<double>();
  r.valid_fraction = v.at("valid_fraction").get<double>();
  r.mean_confidence = v.at("mean_confidence").get<double>();
  r.width = v.at("width").get<int>();
  r.height = v.at("height").get<int>();
  return r;
}

bool IsRankSummary(const std::string& file_name) {
  return file_name.rfind("depth_summary.rank", 0) == 0 && file_name.size() > 5 &&
         file_name.compare(file_name.size() - 5, 5, ".json") == 0;
}

}  // namespace

std::string DepthSummaryPath(const std::string& out_dir, int rank, int num_ranks) {
  if (num_ranks <= 1) return JoinPath(out_dir, "depth_summary.json");
  return JoinPath(out_dir, "depth_summary.rank" + std::to_string(rank) + ".json");
}

void WriteDepthSummary(const std::string& path, const MvsScene& scene, const DepthEstimatorOptions& options,
                       int threads, const std::vector<ViewDepthResult>& results, const ViewDepthResult* in_progress) {
  nlohmann::json summary;
  summary["weights"] = options.weights;
  summary["iterations"] = options.iterations;
  summary["num_views"] = options.num_views;
  summary["device"] = options.device;
  summary["bf16"] = options.bf16;
  summary["adaptive_threshold"] = options.adaptive_threshold;
  summary["threads"] = threads;
  for (const std::string& w : scene.warnings) summary["warnings"].push_back(w);
  summary["views"] = nlohmann::json::array();
  // Problem order, as a one-process run lists them.
  std::vector<ViewDepthResult> sorted = results;
  SortByProblemOrder(scene, &sorted);
  for (const ViewDepthResult& r : sorted) summary["views"].push_back(ToJson(r));
  if (in_progress != nullptr) summary["views"].push_back(ToJson(*in_progress));
  WriteFileAtomically(path, [&](std::ostream& o) { o << summary.dump(2) << "\n"; }, false);
}

std::map<std::string, ViewDepthResult> ReadEarlierDepthFigures(const std::string& out_dir) {
  std::vector<std::string> files = {JoinPath(out_dir, "depth_summary.json")};
  std::error_code ec;
  for (std::filesystem::directory_iterator it(out_dir, ec), end; !ec && it != end; it.increment(ec)) {
    if (IsRankSummary(it->path().filename().string())) files.push_back(it->path().string());
  }
  std::sort(files.begin() + 1, files.end());
  std::map<std::string, ViewDepthResult> figures;
  for (const std::string& file : files) {
    std::ifstream in(file);
    const nlohmann::json earlier = nlohmann::json::parse(in, nullptr, /*allow_exceptions=*/false);
    if (!earlier.is_object() || !earlier.contains("views") || !earlier["views"].is_array()) continue;
    for (const nlohmann::json& v : earlier["views"]) {
      if (!v.is_object() || !v.contains("name") || !v["name"].is_string()) continue;
      ViewDepthResult& f = figures[v["name"].get<std::string>()];
      if (v.contains("seconds") && v["seconds"].is_number()) f.seconds = v["seconds"].get<double>();
      if (v.contains("iterations_run") && v["iterations_run"].is_number_integer()) {
        f.iterations_run = v["iterations_run"].get<int>();
      }
    }
  }
  return figures;
}

void RemoveRankDepthSummaries(const std::string& out_dir) {
  std::error_code ec;
  std::vector<std::filesystem::path> stale;
  for (std::filesystem::directory_iterator it(out_dir, ec), end; !ec && it != end; it.increment(ec)) {
    if (IsRankSummary(it->path().filename().string())) stale.push_back(it->path());
  }
  for (const auto& p : stale) std::filesystem::remove(p, ec);
}

std::string DepthResultsToJson(const std::vector<ViewDepthResult>& results) {
  nlohmann::json all = nlohmann::json::array();
  for (const ViewDepthResult& r : results) all.push_back(ToJson(r));
  return all.dump();
}

std::vector<ViewDepthResult> DepthResultsFromJson(const std::string& text) {
  const nlohmann::json all = nlohmann::json::parse(text, nullptr, /*allow_exceptions=*/false);
  if (!all.is_array()) throw std::runtime_error("depth results: not a JSON array");
  std::vector<ViewDepthResult> results;
  try {
    for (const nlohmann::json& v : all) results.push_back(FromJson(v));
  } catch (const nlohmann::json::exception& e) {
    throw std::runtime_error(std::string("depth results: ") + e.what());
  }
  return results;
}

void SortByProblemOrder(const MvsScene& scene, std::vector<ViewDepthResult>* results) {
  std::map<std::string, size_t> order;
  for (size_t i = 0; i < scene.problems.size(); ++i) order.emplace(scene.views[scene.problems[i].ref].name, i);
  const auto index = [&](const ViewDepthResult& r) {
    const auto it = order.find(r.name);
    return it == order.end() ? order.size() : it->second;
  };
  std::stable_sort(results->begin(), results->end(),
                   [&](const ViewDepthResult& a, const ViewDepthResult& b) { return index(a) < index(b); });
}

int LogDepthResults(const std::vector<ViewDepthResult>& results) {
  int failed = 0;
  for (const ViewDepthResult& r : results) failed += r.status.rfind("failed", 0) == 0;
  LOG_INFO << "depth maps: " << results.size() - failed << " ok, " << failed << " failed";
  return failed;
}

std::vector<double> DepthProblemCosts(const MvsScene& scene, const DepthEstimatorOptions& options) {
  std::vector<double> costs;
  for (const MvsProblem& problem : scene.problems) {
    const MvsView& ref = scene.views[problem.ref];
    const WorkingSize size = ComputeWorkingSize(ref.width, ref.height, options.max_image_size, options.width,
                                                options.height, options.input_scale);
    const int views = std::min<int>(options.num_views, 1 + static_cast<int>(problem.sources.size()));
    costs.push_back(static_cast<double>(size.width) * size.height * views);
  }
  return costs;
}

}  // namespace igev::mvs
