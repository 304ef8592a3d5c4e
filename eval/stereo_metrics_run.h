// Stereo benchmark runner: lists a dataset folder's pairs, runs one or more disparity methods on
// every pair (always OpenCV SGBM beside the network, so each report has a classical peer), scores
// them with eval/stereo_metrics.h and writes the per-image and mean tables (markdown, CSV, JSON),
// colourised error maps and disparity PNGs. No LibTorch: the network enters through StereoMethod.
//
// Output files in out_dir:
//   stereo_eval.md, stereo_eval.csv, stereo_eval.json   per-image rows, means, authors' headline
//   <method>/<pair>_disp.png     colourised disparity (turbo, 0 .. the pair's max GT disparity)
//   <method>/<pair>_disp16.png   16-bit PNG, round(d · 256), the KITTI submission encoding
//   <method>/<pair>_error.png    |pred − gt| colourised 0 .. error_clip_px (saturated above), black
//                                where there is no GT
//   gt/<pair>_disp.png           the GT with the same colours
// A pair that cannot be read or a method that fails on it is recorded as failed (with the reason)
// and the run continues.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "eval/sgbm.h"
#include "io/stereo_datasets.h"
#include "eval/stereo_metrics.h"

namespace igev::eval {

// A disparity method under evaluation.
class StereoMethod {
 public:
  virtual ~StereoMethod() = default;
  // Short name used in tables and as the output sub-folder ("sgbm", "igev").
  virtual std::string name() const = 0;
  // One line describing the configuration (written into the reports).
  virtual std::string description() const = 0;
  // left/right: CV_8UC3 RGB of one size. Returns the left disparity, CV_32FC1 of that size.
  virtual cv::Mat Compute(const cv::Mat& left_rgb, const cv::Mat& right_rgb, const io::StereoSampleInfo& info) = 0;
};

// SGBM as a StereoMethod: numDisparities from the pair's max disparity, or the dataset's default.
class SgbmStereoMethod : public StereoMethod {
 public:
  SgbmStereoMethod(const SgbmOptions& options, io::StereoDataset dataset, double max_disparity_override = 0);
  std::string name() const override { return "sgbm"; }
  std::string description() const override;
  cv::Mat Compute(const cv::Mat& left_rgb, const cv::Mat& right_rgb, const io::StereoSampleInfo& info) override;

 private:
  SgbmMatcher matcher_;
  io::StereoDataset dataset_;
  double max_disparity_override_;
};

struct StereoEvalOptions {
  io::StereoDataset dataset = io::StereoDataset::kMiddlebury2014;
  // Dataset folder (layouts: io/stereo_datasets.h). Required.
  std::string root;
  io::StereoDatasetOptions dataset_options;
  StereoMetricsOptions metrics;
  // Where tables and maps go; empty writes nothing.
  std::string out_dir;
  // Write the PNG maps (error, disparity) besides the tables.
  bool write_maps = true;
  // Error map colour saturation, pixels.
  float error_clip_px = 5.0f;
  // Evaluate only the first max_pairs pairs (0 = all) / only these pair names (empty = all).
  int max_pairs = 0;
  std::vector<std::string> only_pairs;

  void Check() const;
};

// One (pair, method) evaluation.
struct StereoPairResult {
  std::string pair;
  std::string method;
  bool ok = false;
  std::string error;         // why it failed (when !ok)
  int width = 0, height = 0;
  StereoImageErrors errors;  // valid when ok
  double seconds = 0;        // the method's wall time on the pair
};

// Means of one method over its scored pairs.
struct StereoMethodSummary {
  std::string method;
  std::string description;
  int num_ok = 0, num_failed = 0;
  bool has_noc = false;  // every scored pair had a non-occlusion mask
  StereoMetricValues mean_all, pooled_all, mean_noc, pooled_noc;
  double mean_seconds = 0;
};

struct StereoEvalReport {
  io::StereoDataset dataset = io::StereoDataset::kMiddlebury2014;
  std::string root;
  StereoMetricsOptions metrics;
  std::vector<std::string> pairs;          // evaluated pair names, in order
  std::vector<StereoPairResult> results;   // pair-major, methods in the given order
  std::vector<StereoMethodSummary> summaries;
  int num_failed = 0;                      // failed (pair, method) results
};

// Runs every method on every pair. Throws igev::DataError when the root holds no pair.
StereoEvalReport RunStereoEval(const StereoEvalOptions& options, const std::vector<StereoMethod*>& methods);

// Fills the report's summaries from its results.
void SummarizeStereoReport(StereoEvalReport* report, const std::vector<StereoMethod*>& methods);

// The benchmark whose authors' protocol applies to a dataset (middlebury2001 -> Middlebury).
StereoBenchmark BenchmarkOf(io::StereoDataset dataset);

std::string StereoReportMarkdown(const StereoEvalReport& report);
std::string StereoReportCsv(const StereoEvalReport& report);
std::string StereoReportJson(const StereoEvalReport& report);
// Writes stereo_eval.{md,csv,json} into out_dir (atomically).
void WriteStereoReport(const StereoEvalReport& report, const std::string& out_dir);

}  // namespace igev::eval
