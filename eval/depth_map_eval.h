// Depth maps against ground-truth depth maps of the same views (the synthetic scenes' depth_gt/, a
// user's rendered or scanned ground truth): how much of each view is right, before fusion decides
// what to keep. This separates the depth network from fusion and from COLMAP's cameras, which a
// cloud score (eval/cloud_eval.h) mixes.
//
// Per view, on the pixels whose ground truth is positive and finite:
//   abs-rel        mean |z - z_gt| / z_gt, a pixel without a positive finite prediction counting 1
//                  (as eval/multiview_eval.h);
//   within t       share of those pixels whose relative error is below t (each relative threshold);
//   with confidence maps and min_confidence > 0: the share of those pixels whose confidence is above
//   it ("kept"), and the share within t among the kept ones (what a confidence filter buys).
// A prediction of another size than its ground truth (a working size) is resized to it by nearest
// neighbour, which keeps depth edges instead of blending the two sides; the confidence map likewise.
// The pooled row weighs every pixel alike.
//
// Files: every <gt_dir>/*.pfm (or COLMAP .bin) is a view; its prediction is the file of the same name in
// pred_dir and its confidence the same name in confidence_dir. A missing prediction is a DataError.
// Outputs in out_dir: depth_eval.md, depth_eval.csv, depth_eval.json (one row per view and a pooled
// row), and error/<view>.png: the relative error in percent, 0 (dark blue) .. error_clip_percent (dark
// red), black without ground truth.
#pragma once

#include <string>
#include <vector>

#include <opencv2/core.hpp>

namespace igev::eval {

struct DepthMapEvalOptions {
  std::vector<double> relative_thresholds = {0.005, 0.01, 0.03};  // each in (0, 1)
  double min_confidence = 0;         // 0 = no confidence columns; else needs confidence maps
  float error_clip_percent = 3.0f;   // colour scale of the error maps
  bool write_maps = true;

  void Check() const;  // throws igev::Error naming the bad option
};

struct DepthMapScore {
  std::string name;                    // the view's file name without extension; "pooled"
  size_t num_ground_truth = 0;         // pixels with ground truth
  size_t num_predicted = 0;            // of them, with a positive finite prediction
  double abs_rel = 0;
  std::vector<double> within;          // per relative threshold, share of num_ground_truth
  size_t num_confident = 0;            // of num_ground_truth, confidence > min_confidence
  std::vector<double> confident_within;  // per threshold, share of num_confident (empty without)
};

// Scores one view. `confidence` may be empty (then no confidence columns). Sizes may differ from the
// ground truth's (nearest-neighbour resize). The relative error map (NaN without ground truth, +inf
// without prediction) goes to *error_map when given.
DepthMapScore ScoreDepthMap(const std::string& name, const cv::Mat& prediction, const cv::Mat& ground_truth,
                            const cv::Mat& confidence, const DepthMapEvalOptions& options,
                            cv::Mat* error_map = nullptr);

// Sums per-view scores into one, weighing every pixel alike.
DepthMapScore PoolDepthMapScores(const std::vector<DepthMapScore>& views);

struct DepthMapEvalReport {
  std::string prediction_dir, ground_truth_dir, confidence_dir;
  DepthMapEvalOptions options;
  std::vector<DepthMapScore> views;
  DepthMapScore pooled;
};

// Scores every ground-truth map of ground_truth_dir (sorted by name). confidence_dir may be empty.
// With out_dir non-empty, writes the tables and (options.write_maps) the error maps there, atomically.
DepthMapEvalReport EvaluateDepthMapFolders(const std::string& prediction_dir, const std::string& ground_truth_dir,
                                           const std::string& confidence_dir, const DepthMapEvalOptions& options,
                                           const std::string& out_dir);

std::string DepthMapReportMarkdown(const DepthMapEvalReport& report);
void WriteDepthMapReport(const DepthMapEvalReport& report, const std::string& out_dir);

}  // namespace igev::eval
