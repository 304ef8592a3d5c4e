// A reconstructed point cloud against a ground-truth cloud, scored as the Tanks and Temples
// (Knapitsch et al. 2017) and ETH3D (Schöps et al. 2017) MVS benchmarks score one, for scenes that
// have no DTU observation masks (the synthetic demo, a user's own ground truth):
//   precision(t) = fraction of prediction points within t of their nearest ground-truth point,
//   recall(t)    = fraction of ground-truth points within t of their nearest prediction point,
//   F(t)         = 2 P R / (P + R)  (0 when both are 0).
// Also the DTU-style means and medians of the same distances, without a cut-off: accuracy
// (prediction -> ground truth) and completeness (ground truth -> prediction).
// Both clouds are first thinned to `resolution` with the DTU greedy radius thinning
// (eval/point_search.h), so that a dense patch does not outweigh a sparse one; the benchmarks
// voxel-downsample for the same reason. Distances are exact (KD-tree). The benchmarks' own scripts
// are Python (Open3D); this is their arithmetic on the project's DTU search code, so the two
// evaluations share one thinning and one nearest-neighbour implementation.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

namespace igev::eval {

struct CloudEvalOptions {
  // Distance thresholds t, in the ground truth's units; at least one, each > 0.
  std::vector<double> thresholds;
  // Radius of the greedy thinning of both clouds (same units); 0 = no thinning. >= 0.
  double resolution = 0;
  // Threads of the thinning and the nearest-neighbour queries. >= 1.
  int num_threads = 2;

  bool Check() const;  // throws igev::Error naming the bad option
};

struct CloudEvalAtThreshold {
  double threshold = 0;
  double precision = 0;  // in [0, 1]
  double recall = 0;
  double fscore = 0;
};

struct CloudEvalMetrics {
  size_t num_prediction = 0;        // points read
  size_t num_ground_truth = 0;
  size_t num_prediction_used = 0;   // after thinning
  size_t num_ground_truth_used = 0;
  double accuracy_mean = 0;         // prediction -> ground truth
  double accuracy_median = 0;
  double completeness_mean = 0;     // ground truth -> prediction
  double completeness_median = 0;
  std::vector<CloudEvalAtThreshold> at;  // one per threshold, in the options' order
};

// The thinned clouds and each point's distance to the other cloud (for error-coloured clouds).
struct CloudEvalDetails {
  std::vector<Eigen::Vector3d> prediction, ground_truth;
  std::vector<double> prediction_to_ground_truth, ground_truth_to_prediction;
};

// Throws igev::Error for bad options; DataError, naming the cloud's source, for an empty cloud or a
// non-finite point.
CloudEvalMetrics EvaluateCloud(const std::vector<Eigen::Vector3d>& prediction,
                               const std::vector<Eigen::Vector3d>& ground_truth, const CloudEvalOptions& options,
                               const std::string& prediction_source = "prediction",
                               const std::string& ground_truth_source = "ground truth",
                               CloudEvalDetails* details = nullptr);

// Reads both PLY files (their vertices; io/point_cloud.h) and scores them. DataError names the file.
CloudEvalMetrics EvaluateCloudFiles(const std::string& prediction_ply, const std::string& ground_truth_ply,
                                    const CloudEvalOptions& options, CloudEvalDetails* details = nullptr);

// Writes <out_dir>/pred_error.ply (the thinned prediction coloured by its distance to the ground truth)
// and gt_error.ply (the ground truth by its distance to the prediction): white at 0 to red at
// `saturation` and beyond, the DTU evaluation's colours (DtuErrorColor).
void WriteCloudErrorClouds(const std::string& out_dir, const CloudEvalDetails& details, double saturation);

// A markdown table of the metrics (one row per threshold, the means above it).
std::string FormatCloudEvalMarkdown(const CloudEvalMetrics& metrics, const std::string& prediction,
                                    const std::string& ground_truth);

// Writes <out_dir>/cloud_eval.md and cloud_eval.json (atomically; creates out_dir).
void WriteCloudEvalReport(const std::string& out_dir, const CloudEvalMetrics& metrics, const std::string& prediction,
                          const std::string& ground_truth, const CloudEvalOptions& options);

}  // namespace igev::eval
