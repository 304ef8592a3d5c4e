// JSON summary and the file-writing entry point of fusion (fusion.h): fused.ply, mask/,
// fusion_summary.json and fused_preview.png (the cloud seen from up to three input cameras).
#include <cmath>

#include <nlohmann/json.hpp>

#include "fusion/cloud_render.h"
#include "fusion/fusion.h"
#include "io/base/check.h"
#include "io/base/file_util.h"
#include "io/base/logging.h"
#include "io/point_cloud.h"

namespace igev::fusion {

void WriteFusionSummaryJson(const std::string& path, const FusionSummary& summary, const FusionOptions& options) {
  nlohmann::json j;
  j["mode"] = summary.mode;
  nlohmann::json opt;
  opt["max_source_views"] = options.max_source_views;
  opt["min_texture"] = options.min_texture;
  if (options.min_texture > 0) opt["texture_window"] = options.texture_window;
  if (options.mode == FusionMode::kDynamic) {
    j["dynamic_search"] = summary.dynamic_search;
    j["log_scale"] = summary.log_scale;
    j["pixel_threshold_scale"] = std::pow(10.0, summary.log_scale) * 4;    // thre1
    j["depth_threshold_scale"] = std::pow(10.0, summary.log_scale) * 1300;  // thre2
    opt["target_ratio"] = options.dynamic_target_ratio;
    opt["rounds"] = options.dynamic_rounds;
    opt["log_scale_min"] = options.dynamic_log_scale_min;
    opt["log_scale_max"] = options.dynamic_log_scale_max;
    opt["min_confidence"] = options.dynamic_min_confidence;
    nlohmann::json rounds = nlohmann::json::array();
    for (const SearchRound& r : summary.rounds) rounds.push_back({{"log_scale", r.log_scale}, {"mean_kept_ratio", r.mean_kept_ratio}});
    j["rounds"] = rounds;
  } else {
    opt["geo_pixel_thres"] = options.geo_pixel_thres;
    opt["geo_depth_thres"] = options.geo_depth_thres;
    opt["geo_mask_thres"] = options.geo_mask_thres;
    opt["photo_thres"] = options.photo_thres;
  }
  j["options"] = opt;
  j["num_points"] = summary.num_points;
  j["num_reference_views"] = summary.num_reference_views;
  j["mean_kept_ratio"] = summary.mean_kept_ratio;
  j["seconds"] = summary.seconds;
  j["passes"] = summary.passes;
  j["cache"] = {{"loads", summary.cache.misses},
                {"hits", summary.cache.hits},
                {"evictions", summary.cache.evictions},
                {"peak_bytes", summary.cache.peak_bytes},
                {"peak_entries", summary.cache.peak_entries},
                {"ranks", summary.num_ranks}};
  nlohmann::json views = nlohmann::json::array();
  for (const ViewFusionStats& v : summary.views) {
    nlohmann::json jv = {{"id", v.id}, {"name", v.name}, {"fused", v.fused}};
    if (v.fused) {
      jv["num_sources"] = v.num_sources;
      jv["width"] = v.width;
      jv["height"] = v.height;
      jv["kept"] = v.kept;
      jv["kept_ratio"] = v.kept_ratio;
      if (v.geo_kept != v.kept) jv["geo_kept"] = v.geo_kept;
    }
    if (!v.skipped.empty()) jv["skipped"] = v.skipped;
    views.push_back(jv);
  }
  j["views"] = views;
  WriteFileAtomically(path, [&](std::ostream& out) { out << j.dump(2) << "\n"; }, false);
}

FusionSummary RunFusion(const FusionInput& input, const FusionOptions& options, const std::string& output_dir,
                        const std::string& ply_path, cluster::ProcessGroup* group) {
  THROW_CHECK(!output_dir.empty());
  CreateDirs(output_dir);
  FusionResult result = FuseDepthMaps(input, options, JoinPath(output_dir, "mask"), group);
  if (group != nullptr && group->rank() != 0) return result.summary;
  const std::string ply = ply_path.empty() ? JoinPath(output_dir, "fused.ply") : ply_path;
  io::WritePointCloudPly(ply, result.cloud);
  WriteFusionSummaryJson(JoinPath(output_dir, "fusion_summary.json"), result.summary, options);
  LOG_INFO << "Wrote " << ply << " (" << result.cloud.size() << " points) and "
           << JoinPath(output_dir, "fusion_summary.json");
  // A picture of the cloud from a few input cameras; a failure here loses nothing else.
  const std::string preview = JoinPath(output_dir, "fused_preview.png");
  try {
    if (result.cloud.size() > 0) {
      WriteCloudPreview(preview, result.cloud, input.views);
      LOG_INFO << "Wrote " << preview;
    }
  } catch (const Error& e) {
    LOG_WARNING << "no preview " << preview << ": " << e.what();
  }
  return result.summary;
}

}  // namespace igev::fusion
