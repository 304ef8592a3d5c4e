// Depth of real multi-view images against ground truth: rectified multi-baseline sets
// (io/multibaseline.h) scored as disparity per view step and as depth, with two-view methods run on
// the nearest rectified pair beside the multi-view network. No LibTorch: the networks enter through
// MultiViewMethod (apps/eval_mvs.cc).
//
// Cameras: one pinhole camera of focal length `focal` (pixels, a stated constant: the sets publish
// none), principal point at the image centre, view k at x = k (baseline 1 per step), so depth
// z = focal / d for a disparity d per step. Depth is therefore relative, and abs-rel
// (|z - z_gt| / z_gt = |d_gt / d - 1|) does not depend on the focal length.
//
// Scores on the evaluation mask (ground truth > 0, AND the optional mask file's non-zero pixels):
//   EPE, bad-1/2/3/4 of the per-step disparity (eval/stereo_metrics.h, no 192 px cap), and abs-rel of
//   depth; a pixel without a positive finite prediction counts as abs-rel 1 (no depth) and as
//   infinitely wrong in disparity.
//
// Output files in out_dir:
//   mvs_eval.md, mvs_eval.csv, mvs_eval.json   one row per (set, method)
//   <set>/<method>_disp.png                    colourised disparity per step (turbo, 0 .. the set's max GT)
//   <set>/<method>_error.png                   |pred - gt| colourised 0 .. error_clip_px, black without GT
//   <set>/<method>_disp.pfm                    the prediction, per step (float)
//   <set>/gt_disp.png                          the ground truth in the same colours
#pragma once

#include <memory>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "eval/stereo_metrics.h"
#include "eval/stereo_metrics_run.h"
#include "io/multibaseline.h"

namespace igev::eval {

// What a method knows of a set besides its images.
struct MultiViewContext {
  double focal = 400;            // pixels; depth = focal / disparity-per-step
  double min_disparity = 2;      // per step: the depth range sampled is [focal / max, focal / min]
  double max_disparity = 20;
  std::string work_dir;          // scratch folder for the method (may be empty)
};

class MultiViewMethod {
 public:
  virtual ~MultiViewMethod() = default;
  virtual std::string name() const = 0;         // table row and file name ("igev-mvs", "sgbm", ...)
  virtual std::string description() const = 0;  // one line: configuration
  // The reference view's disparity per step, CV_32FC1 at the set's image size.
  virtual cv::Mat Compute(const io::MultiBaselineSet& set, const MultiViewContext& context) = 0;
};

// A two-view method on the reference and its right neighbour (+x, one step), whose disparity is the
// disparity per step. A reference without a right neighbour is matched against its left neighbour
// with both images mirrored left to right, and the result is mirrored back.
class NearestPairMethod : public MultiViewMethod {
 public:
  // `stereo` is not owned; `label` names the row (e.g. "sgbm", "igev-stereo").
  NearestPairMethod(StereoMethod* stereo, std::string label);
  std::string name() const override { return label_; }
  std::string description() const override;
  cv::Mat Compute(const io::MultiBaselineSet& set, const MultiViewContext& context) override;

 private:
  StereoMethod* stereo_;
  std::string label_;
};

struct MultiViewEvalOptions {
  std::vector<std::string> sets;           // set folders
  io::MultiBaselineOptions set_options;
  std::string mask_path;                   // optional evaluation mask (non-zero = evaluate); one set only
  MultiViewContext context;
  std::string out_dir;                     // "" writes nothing
  bool write_maps = true;
  float error_clip_px = 5.0f;

  void Check() const;
};

struct MultiViewResult {
  std::string set, method;
  bool ok = false;
  std::string error;
  StereoErrorCounts counts;      // disparity per step on the evaluation mask
  double abs_rel = 0;            // mean over the mask
  double seconds = 0;
};

struct MultiViewSetInfo {
  std::string name, layout, gt_path;
  int num_views = 0, reference = 0, width = 0, height = 0;
  int64_t evaluated_pixels = 0;
};

struct MultiViewEvalReport {
  MultiViewContext context;
  std::string mask_path;
  std::vector<MultiViewSetInfo> sets;
  std::vector<MultiViewResult> results;    // set-major, methods in the given order
  std::vector<std::string> method_descriptions;
  int num_failed = 0;
};

// Mean abs-rel of depth over `mask` (see the file comment). pred, gt: CV_32FC1 disparities per step.
double DepthAbsRel(const cv::Mat& pred, const cv::Mat& gt, const cv::Mat& mask);

// Runs every method on every set. A set that cannot be read throws (igev::DataError naming it); a
// method that fails on a set is recorded and the run goes on.
MultiViewEvalReport RunMultiViewEval(const MultiViewEvalOptions& options, const std::vector<MultiViewMethod*>& methods);

std::string MultiViewReportMarkdown(const MultiViewEvalReport& report);
std::string MultiViewReportCsv(const MultiViewEvalReport& report);
std::string MultiViewReportJson(const MultiViewEvalReport& report);
void WriteMultiViewReport(const MultiViewEvalReport& report, const std::string& out_dir);

}  // namespace igev::eval
