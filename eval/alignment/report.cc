// JSON and markdown reports of an alignment (declared in align.h).
#include <Eigen/Geometry>
#include <cmath>
#include <iomanip>
#include <nlohmann/json.hpp>
#include <sstream>

#include "eval/alignment/align.h"

namespace igev::align {
namespace {

using nlohmann::json;

json MatrixJson(const Eigen::MatrixXd& m) {
  json rows = json::array();
  for (int r = 0; r < m.rows(); ++r) {
    json row = json::array();
    for (int c = 0; c < m.cols(); ++c) row.push_back(m(r, c));
    rows.push_back(row);
  }
  return rows;
}

json VectorJson(const Eigen::Vector3d& v) { return json::array({v.x(), v.y(), v.z()}); }

json Sim3Json(const Sim3& sim) {
  const Eigen::AngleAxisd aa(sim.rotation);
  json j;
  j["scale"] = sim.scale;
  j["rotation"] = MatrixJson(sim.rotation);
  j["rotation_angle_deg"] = aa.angle() * 180.0 / M_PI;
  j["rotation_axis"] = VectorJson(aa.axis());
  j["translation"] = VectorJson(sim.translation);
  j["matrix"] = MatrixJson(sim.Matrix());
  return j;
}

json StatsJson(const ErrorStats& s) { return {{"median", s.median}, {"max", s.max}, {"mean", s.mean}, {"count", s.count}}; }

struct Summary {
  ErrorStats center_all, center_inliers, angle_all, angle_inliers;
};

Summary Summarize(const Sim3EstimationResult& cameras) {
  std::vector<double> c_all, c_in, a_all, a_in;
  for (const auto& e : cameras.errors) {
    c_all.push_back(e.center_error);
    a_all.push_back(e.angular_error_deg);
    if (!e.outlier) {
      c_in.push_back(e.center_error);
      a_in.push_back(e.angular_error_deg);
    }
  }
  return {ComputeErrorStats(c_all), ComputeErrorStats(c_in), ComputeErrorStats(a_all), ComputeErrorStats(a_in)};
}

std::string Num(double v, int precision = 6) {
  std::ostringstream s;
  s << std::setprecision(precision) << v;
  return s.str();
}

}  // namespace

std::string AlignmentReportJson(const AlignResult& result) {
  const Sim3EstimationResult& cameras = result.cameras;
  const Summary summary = Summarize(cameras);
  const double scene = cameras.scene_size;
  json j;
  j["model"] = result.model_path;
  j["reference"] = result.reference_path;
  j["reference_format"] = ReferenceFormatName(result.reference_format);
  j["num_model_images"] = result.num_model_images;
  j["num_reference_cameras"] = result.num_reference_cameras;
  j["num_matched"] = cameras.errors.size();
  j["num_outliers"] = cameras.num_outliers;
  j["scene_size"] = scene;
  j["scene_size_definition"] = "median distance of the matched reference camera centres from their centroid";
  j["transform"] = Sim3Json(result.transform);
  j["camera_transform"] = Sim3Json(cameras.transform);
  j["initial_transform"] = Sim3Json(cameras.initial_transform);
  j["refined"] = cameras.refined;
  j["solver_summary"] = cameras.solver_summary;
  j["center_error"] = {{"all", StatsJson(summary.center_all)}, {"inliers", StatsJson(summary.center_inliers)}};
  j["center_error_relative"] = {{"median", scene > 0 ? summary.center_all.median / scene : 0.0},
                                {"max", scene > 0 ? summary.center_all.max / scene : 0.0},
                                {"inliers_median", scene > 0 ? summary.center_inliers.median / scene : 0.0}};
  j["angular_error_deg"] = {{"all", StatsJson(summary.angle_all)}, {"inliers", StatsJson(summary.angle_inliers)}};
  json per_camera = json::array();
  json outliers = json::array();
  for (const auto& e : cameras.errors) {
    per_camera.push_back({{"name", e.name},
                          {"center_error", e.center_error},
                          {"center_error_relative", scene > 0 ? e.center_error / scene : 0.0},
                          {"angular_error_deg", e.angular_error_deg},
                          {"outlier", e.outlier}});
    if (e.outlier) outliers.push_back(e.name);
  }
  j["cameras"] = per_camera;
  j["outliers"] = outliers;
  j["unmatched_model_images"] = result.unmatched_model;
  j["unmatched_reference_cameras"] = result.unmatched_reference;
  if (result.has_icp) {
    const IcpResult& icp = result.icp;
    j["icp"] = {{"accepted", icp.accepted},
                {"rigid", MatrixJson(icp.rigid)},
                {"max_correspondence_distance", icp.max_correspondence_distance},
                {"initial_fitness", icp.initial_fitness},
                {"initial_rmse", icp.initial_rmse},
                {"fitness", icp.fitness},
                {"rmse", icp.rmse},
                {"num_source_points", icp.num_source_points},
                {"num_target_points", icp.num_target_points}};
  } else {
    j["icp"] = nullptr;
  }
  j["written_files"] = result.written_files;
  return j.dump(2);
}

std::string AlignmentReportMarkdown(const AlignResult& result) {
  const Sim3EstimationResult& cameras = result.cameras;
  const Summary summary = Summarize(cameras);
  const double scene = cameras.scene_size;
  const Sim3& t = result.transform;
  const Eigen::AngleAxisd aa(t.rotation);
  std::ostringstream md;
  md << "# Alignment to reference cameras\n\n";
  md << "- model: `" << result.model_path << "`\n";
  md << "- reference: `" << result.reference_path << "` (" << ReferenceFormatName(result.reference_format) << ")\n";
  md << "- cameras: " << cameras.errors.size() << " matched of " << result.num_model_images << " model images and "
     << result.num_reference_cameras << " reference cameras; " << cameras.num_outliers << " outliers\n";
  md << "- scene size (median distance of reference centres from their centroid): " << Num(scene) << "\n\n";
  md << "| transform | value |\n|---|---|\n";
  md << "| scale | " << Num(t.scale, 8) << " |\n";
  md << "| rotation angle (deg) | " << Num(aa.angle() * 180.0 / M_PI) << " |\n";
  md << "| rotation axis | " << Num(aa.axis().x()) << ", " << Num(aa.axis().y()) << ", " << Num(aa.axis().z())
     << " |\n";
  md << "| translation | " << Num(t.translation.x()) << ", " << Num(t.translation.y()) << ", "
     << Num(t.translation.z()) << " |\n";
  if (result.has_icp) {
    md << "| ICP | " << (result.icp.accepted ? "accepted" : "rejected") << ", fitness "
       << Num(result.icp.initial_fitness, 4) << " -> " << Num(result.icp.fitness, 4) << ", RMSE "
       << Num(result.icp.initial_rmse, 4) << " -> " << Num(result.icp.rmse, 4) << " |\n";
  }
  md << "\n| error | median | max | mean |\n|---|---|---|---|\n";
  auto row = [&](const std::string& label, const ErrorStats& s, double divide) {
    md << "| " << label << " | " << Num(s.median / divide, 4) << " | " << Num(s.max / divide, 4) << " | "
       << Num(s.mean / divide, 4) << " |\n";
  };
  row("centre, all cameras", summary.center_all, 1.0);
  row("centre, inliers", summary.center_inliers, 1.0);
  if (scene > 0) row("centre / scene size, all", summary.center_all, scene);
  row("angle (deg), all cameras", summary.angle_all, 1.0);
  row("angle (deg), inliers", summary.angle_inliers, 1.0);
  md << "\n| camera | centre error | relative | angle (deg) | outlier |\n|---|---|---|---|---|\n";
  for (const auto& e : cameras.errors) {
    md << "| " << e.name << " | " << Num(e.center_error, 4) << " | " << Num(scene > 0 ? e.center_error / scene : 0, 4)
       << " | " << Num(e.angular_error_deg, 4) << " | " << (e.outlier ? "yes" : "") << " |\n";
  }
  if (!result.unmatched_model.empty()) {
    md << "\nModel images without a reference camera: " << result.unmatched_model.size() << "\n";
  }
  return md.str();
}

}  // namespace igev::align
