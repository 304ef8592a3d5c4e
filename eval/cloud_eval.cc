#include "eval/cloud_eval.h"

#include <nlohmann/json.hpp>

#include <cmath>
#include <cstdio>
#include <limits>
#include <sstream>

#include "eval/dtu_eval.h"
#include "eval/point_search.h"
#include "io/base/check.h"
#include "io/base/file_util.h"
#include "io/point_cloud.h"

namespace igev::eval {
namespace {

std::vector<Eigen::Vector3d> Thinned(const std::vector<Eigen::Vector3d>& points, const CloudEvalOptions& options) {
  if (options.resolution <= 0) return points;
  const std::vector<uint32_t> keep = GreedyRadiusThinning(points, options.resolution, options.num_threads);
  std::vector<Eigen::Vector3d> out;
  out.reserve(keep.size());
  for (uint32_t i : keep) out.push_back(points[i]);
  return out;
}

double FractionBelow(const std::vector<double>& distances, double threshold) {
  size_t n = 0;
  for (double d : distances) n += d < threshold;
  return static_cast<double>(n) / static_cast<double>(distances.size());
}

std::string Fixed(double value, int digits) {
  char buffer[64];
  std::snprintf(buffer, sizeof(buffer), "%.*f", digits, value);
  return buffer;
}

// Enough significant digits for distances of any scene scale.
std::string Distance(double value) {
  char buffer[64];
  std::snprintf(buffer, sizeof(buffer), "%.4g", value);
  return buffer;
}

}  // namespace

bool CloudEvalOptions::Check() const {
  THROW_CHECK(!thresholds.empty()) << "cloud evaluation: give at least one distance threshold";
  for (double t : thresholds) THROW_CHECK(std::isfinite(t) && t > 0) << "cloud evaluation: threshold " << t;
  THROW_CHECK(std::isfinite(resolution) && resolution >= 0) << "cloud evaluation: resolution " << resolution;
  THROW_CHECK_GE(num_threads, 1);
  return true;
}

CloudEvalMetrics EvaluateCloud(const std::vector<Eigen::Vector3d>& prediction,
                               const std::vector<Eigen::Vector3d>& ground_truth, const CloudEvalOptions& options,
                               const std::string& prediction_source, const std::string& ground_truth_source,
                               CloudEvalDetails* details) {
  options.Check();
  CheckEvaluatedCloud(prediction, prediction_source, "prediction");
  CheckEvaluatedCloud(ground_truth, ground_truth_source, "ground-truth");
  CloudEvalMetrics m;
  m.num_prediction = prediction.size();
  m.num_ground_truth = ground_truth.size();
  const std::vector<Eigen::Vector3d> pred = Thinned(prediction, options);
  const std::vector<Eigen::Vector3d> gt = Thinned(ground_truth, options);
  m.num_prediction_used = pred.size();
  m.num_ground_truth_used = gt.size();

  const NearestNeighborIndex gt_index(gt);
  const NearestNeighborIndex pred_index(pred);
  const std::vector<double> pred_to_gt = gt_index.Distances(pred, options.num_threads);
  const std::vector<double> gt_to_pred = pred_index.Distances(gt, options.num_threads);
  m.accuracy_mean = NumpyMean(pred_to_gt);
  m.accuracy_median = NumpyMedian(pred_to_gt);
  m.completeness_mean = NumpyMean(gt_to_pred);
  m.completeness_median = NumpyMedian(gt_to_pred);
  for (double t : options.thresholds) {
    CloudEvalAtThreshold r;
    r.threshold = t;
    r.precision = FractionBelow(pred_to_gt, t);
    r.recall = FractionBelow(gt_to_pred, t);
    r.fscore = r.precision + r.recall > 0 ? 2 * r.precision * r.recall / (r.precision + r.recall) : 0;
    m.at.push_back(r);
  }
  if (details != nullptr) *details = {pred, gt, pred_to_gt, gt_to_pred};
  return m;
}

CloudEvalMetrics EvaluateCloudFiles(const std::string& prediction_ply, const std::string& ground_truth_ply,
                                    const CloudEvalOptions& options, CloudEvalDetails* details) {
  options.Check();
  const std::vector<Eigen::Vector3d> pred = ToDoublePoints(io::ReadPointCloudPly(prediction_ply).points);
  const std::vector<Eigen::Vector3d> gt = ToDoublePoints(io::ReadPointCloudPly(ground_truth_ply).points);
  return EvaluateCloud(pred, gt, options, prediction_ply, ground_truth_ply, details);
}

void WriteCloudErrorClouds(const std::string& out_dir, const CloudEvalDetails& details, double saturation) {
  THROW_CHECK(std::isfinite(saturation) && saturation > 0) << saturation;
  CreateDirs(out_dir);
  const auto write = [&](const std::string& name, const std::vector<Eigen::Vector3d>& points,
                         const std::vector<double>& distances) {
    THROW_CHECK_EQ(points.size(), distances.size());
    io::PointCloud cloud;
    for (size_t i = 0; i < points.size(); ++i) {
      cloud.points.push_back(points[i].cast<float>());
      cloud.colors.push_back(DtuErrorColor(distances[i], saturation, std::numeric_limits<double>::infinity()));
    }
    io::WritePointCloudPly(JoinPath(out_dir, name), cloud);
  };
  write("pred_error.ply", details.prediction, details.prediction_to_ground_truth);
  write("gt_error.ply", details.ground_truth, details.ground_truth_to_prediction);
}

std::string FormatCloudEvalMarkdown(const CloudEvalMetrics& m, const std::string& prediction,
                                    const std::string& ground_truth) {
  std::ostringstream out;
  out << "Prediction " << prediction << " (" << m.num_prediction << " points, " << m.num_prediction_used
      << " after thinning) against " << ground_truth << " (" << m.num_ground_truth << ", " << m.num_ground_truth_used
      << ").\n\n";
  out << "Accuracy (prediction to ground truth): mean " << Distance(m.accuracy_mean) << ", median "
      << Distance(m.accuracy_median) << ". Completeness (ground truth to prediction): mean "
      << Distance(m.completeness_mean) << ", median " << Distance(m.completeness_median) << ".\n\n";
  out << "| threshold | precision | recall | F-score |\n|---|---|---|---|\n";
  for (const CloudEvalAtThreshold& r : m.at) {
    out << "| " << Distance(r.threshold) << " | " << Fixed(100 * r.precision, 2) << "% | " << Fixed(100 * r.recall, 2)
        << "% | " << Fixed(100 * r.fscore, 2) << "% |\n";
  }
  return out.str();
}

void WriteCloudEvalReport(const std::string& out_dir, const CloudEvalMetrics& m, const std::string& prediction,
                          const std::string& ground_truth, const CloudEvalOptions& options) {
  CreateDirs(out_dir);
  const std::string md = FormatCloudEvalMarkdown(m, prediction, ground_truth);
  WriteFileAtomically(JoinPath(out_dir, "cloud_eval.md"), [&](std::ostream& out) { out << md; }, false);
  nlohmann::json j;
  j["prediction"] = prediction;
  j["ground_truth"] = ground_truth;
  j["resolution"] = options.resolution;
  j["num_prediction"] = m.num_prediction;
  j["num_ground_truth"] = m.num_ground_truth;
  j["num_prediction_used"] = m.num_prediction_used;
  j["num_ground_truth_used"] = m.num_ground_truth_used;
  j["accuracy_mean"] = m.accuracy_mean;
  j["accuracy_median"] = m.accuracy_median;
  j["completeness_mean"] = m.completeness_mean;
  j["completeness_median"] = m.completeness_median;
  nlohmann::json rows = nlohmann::json::array();
  for (const CloudEvalAtThreshold& r : m.at) {
    rows.push_back({{"threshold", r.threshold}, {"precision", r.precision}, {"recall", r.recall}, {"fscore", r.fscore}});
  }
  j["thresholds"] = rows;
  WriteFileAtomically(JoinPath(out_dir, "cloud_eval.json"), [&](std::ostream& out) { out << j.dump(2) << "\n"; },
                      false);
}

}  // namespace igev::eval
