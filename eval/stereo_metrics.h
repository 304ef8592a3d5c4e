// Stereo disparity metrics as the stereo benchmarks and the authors' evaluate_stereo.py define them
// (no LibTorch). Everything works on CV_32FC1 disparity maps in pixels of the evaluated resolution,
// left view, positive (left pixel x matches right pixel x − d).
//
// Per pixel, err = |pred − gt| (the authors' sqrt(sum((pr − gt)²)) over one channel). A pixel is
// evaluated when the region mask is set, gt is finite and, when max_gt_disparity > 0,
// |gt| < max_gt_disparity (evaluate_stereo.py: `flow_gt.abs() < 192`). A non-finite prediction at an
// evaluated pixel counts as infinitely wrong (bad at every threshold, EPE = inf) so that a method
// cannot improve its score by leaving holes; benchmark submissions must be dense.
//
// Metrics (all percentages in 0..100, EPE in pixels):
//   EPE         mean err
//   bad-t       % of err > t, t in {1, 2, 3, 4}
//   D1-KITTI    % of err > 3 px AND err > 5% of |gt| (the official KITTI 2015 "D1" outlier)
//   D1 >3px     % of err > 3 px; what evaluate_stereo.py calls "D1" (same as bad-3)
//
// Aggregation over images, both as the authors do:
//   per-image mean ("mean"): each image's metric, then the mean over images. evaluate_stereo.py
//       uses it for EPE everywhere, and for ETH3D bad-1 and Middlebury bad-2.
//   pooled: counts summed over all pixels of all images, then divided. evaluate_stereo.py uses it
//       for the Scene Flow and KITTI "D1" (>3 px). (The official KITTI figure is also a ratio of
//       summed outlier and pixel counts, to our understanding of the devkit; not checked against it here.)
// Which table column uses which is written in AuthorsProtocol() and in the report header.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

namespace igev::eval {

// Thresholds of the bad-t columns, in pixels (fixed: the column names depend on them).
constexpr int kNumBadThresholds = 4;
constexpr double kBadThresholds[kNumBadThresholds] = {1.0, 2.0, 3.0, 4.0};

struct StereoMetricsOptions {
  // Evaluate only pixels with |gt| < this (evaluate_stereo.py: 192 for Scene Flow, KITTI and
  // Middlebury); <= 0 disables the cap (the official KITTI / Middlebury benchmarks have none).
  double max_gt_disparity = 192;
  // D1-KITTI: a pixel is an outlier when err > d1_abs_px and err > d1_rel * |gt| (KITTI: 3 px, 5%).
  double d1_abs_px = 3.0;
  double d1_rel = 0.05;

  // Throws igev::Error naming the bad field.
  void Check() const;
};

// Sums over the evaluated pixels of one region of one image (or of many, when pooled).
struct StereoErrorCounts {
  int64_t num_pixels = 0;                      // evaluated pixels
  double sum_error = 0;                        // sum of err (inf if a prediction was non-finite)
  int64_t num_bad[kNumBadThresholds] = {0, 0, 0, 0};  // err > kBadThresholds[i]
  int64_t num_d1_kitti = 0;                    // err > 3 px and > 5 % of |gt|
  int64_t num_nonfinite_pred = 0;              // evaluated pixels whose prediction is NaN / inf

  StereoErrorCounts& operator+=(const StereoErrorCounts& other);
};

// Metric values of one region (one image, or aggregated); NaN when there is no evaluated pixel.
struct StereoMetricValues {
  int64_t num_pixels = 0;  // evaluated pixels (summed over images when aggregated)
  int num_images = 0;      // images that contributed (had at least one evaluated pixel)
  double epe = 0;
  double bad[kNumBadThresholds] = {0, 0, 0, 0};
  double d1_kitti = 0;
  // evaluate_stereo.py's "D1" (err > 3 px): the same number as bad[2], kept as its own field so
  // tables can name it.
  double d1_3px() const { return bad[2]; }
};

// Values of one image's counts.
StereoMetricValues ToValues(const StereoErrorCounts& counts);

// Accumulates the errors of `pred` against `gt` over the pixels where `mask` is non-zero (empty mask:
// every pixel), with the rules of the file comment. pred and gt: CV_32FC1 of one size; mask CV_8UC1
// of that size or empty. Throws igev::Error for type or size mismatches.
StereoErrorCounts ComputeStereoErrors(const cv::Mat& pred, const cv::Mat& gt, const cv::Mat& mask,
                                      const StereoMetricsOptions& options = {});

// The two evaluated regions of an image: every valid GT pixel ("all") and the non-occluded ones
// ("noc", only where the dataset has an occlusion mask).
struct StereoImageErrors {
  StereoErrorCounts all;
  StereoErrorCounts noc;
  bool has_noc = false;
};

// gt: CV_32FC1 (non-finite where unknown); valid: CV_8UC1, non-zero where the GT is usable (the
// "all" region); nonocc: CV_8UC1 non-zero on non-occluded pixels, or empty when the dataset has no
// mask (then has_noc = false). The noc region is valid AND nonocc.
StereoImageErrors ComputeStereoImageErrors(const cv::Mat& pred, const cv::Mat& gt, const cv::Mat& valid,
                                           const cv::Mat& nonocc, const StereoMetricsOptions& options = {});

// Mean over images of each image's value (images with no evaluated pixel are skipped, as the
// authors skip NaN means on Scene Flow). num_pixels is the total.
StereoMetricValues MeanOfImages(const std::vector<StereoErrorCounts>& images);
// Pooled over every pixel of every image.
StereoMetricValues Pooled(const std::vector<StereoErrorCounts>& images);

// |pred − gt| where evaluated (as ComputeStereoErrors decides, but without the mask), NaN elsewhere
// (no GT, or beyond max_gt_disparity); +inf where the GT is valid but the prediction is not finite.
cv::Mat StereoErrorMap(const cv::Mat& pred, const cv::Mat& gt, const cv::Mat& valid,
                       const StereoMetricsOptions& options = {});

// Colourised error map (CV_8UC3, RGB): |err| from 0 (dark blue) to clip_px (dark red, turbo
// colormap), saturated above; black where there is no GT.
cv::Mat ColorizeStereoError(const cv::Mat& error_map, float clip_px = 5.0f);

// The headline numbers of a dataset in the authors' evaluate_stereo.py sense.
enum class StereoBenchmark { kSceneFlow, kKitti, kMiddlebury, kEth3d };

// One headline column: what is reported, on which region and with which aggregation.
struct StereoHeadline {
  std::string name;         // e.g. "EPE", "D1 (>3px)", "bad-2"
  std::string region;       // "noc" or "all"
  std::string aggregation;  // "mean" (per-image mean) or "pooled"
};

// evaluate_stereo.py's headline columns per benchmark:
//   Scene Flow: EPE (mean), D1 >3px (pooled), region all (valid = |gt| < 192).
//   KITTI:      EPE (mean), D1 >3px (pooled), region all (disp_occ).
//   ETH3D:      bad-1 (mean), EPE (mean), region noc (mask0nocc == 255).
//   Middlebury: bad-2 (mean), EPE (mean), region noc (mask0nocc == 255, gt < 192).
std::vector<StereoHeadline> AuthorsProtocol(StereoBenchmark benchmark);

// Looks a headline's value up in per-image and pooled aggregates: name is one of "EPE", "bad-1",
// "bad-2", "bad-3", "bad-4", "D1 (>3px)", "D1-KITTI". Throws igev::Error for another name.
double HeadlineValue(const std::string& name, const StereoMetricValues& values);

}  // namespace igev::eval
