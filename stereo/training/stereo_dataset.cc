#include "stereo/training/stereo_dataset.h"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>

#include "io/base/check.h"
#include "io/base/file_util.h"
#include "io/image_io.h"

namespace igev::training {

StereoAugmentOptions::StereoAugmentOptions() {
  // FlowAugmentor: ColorJitter(brightness=0.4, contrast=0.4, saturation=[0, 1.4], hue=0.5/3.14).
  jitter.brightness = 0.4;
  jitter.contrast = 0.4;
  jitter.saturation_min = 0.0;
  jitter.saturation_max = 1.4;
  jitter.hue = 0.5 / 3.14;
}

void StereoAugmentOptions::Check() const {
  THROW_CHECK(crop_height >= 32 && crop_width >= 32) << "StereoAugmentOptions: crop too small";
  THROW_CHECK_LE(min_scale, max_scale) << "StereoAugmentOptions: min_scale > max_scale";
  THROW_CHECK(jitter.hue >= 0 && jitter.hue <= 0.5) << "StereoAugmentOptions: hue must be in [0, 0.5]";
}

void ResizeSparseDisparity(const cv::Mat& disparity, const cv::Mat& valid, double fx, double fy, cv::Mat* out_disp,
                           cv::Mat* out_valid) {
  const int ht1 = static_cast<int>(std::nearbyint(disparity.rows * fy));
  const int wd1 = static_cast<int>(std::nearbyint(disparity.cols * fx));
  *out_disp = cv::Mat::zeros(ht1, wd1, CV_32F);
  *out_valid = cv::Mat::zeros(ht1, wd1, CV_32F);
  for (int y = 0; y < disparity.rows; ++y) {
    for (int x = 0; x < disparity.cols; ++x) {
      if (valid.at<float>(y, x) < 1) continue;
      // numpy: coords * [fx, fy] in float32, np.round (half to even), kept where 0 < xx < wd1, 0 < yy < ht1.
      const int xx = static_cast<int>(std::nearbyint(static_cast<float>(x) * static_cast<float>(fx)));
      const int yy = static_cast<int>(std::nearbyint(static_cast<float>(y) * static_cast<float>(fy)));
      if (xx > 0 && xx < wd1 && yy > 0 && yy < ht1) {
        out_disp->at<float>(yy, xx) = disparity.at<float>(y, x) * static_cast<float>(fx);
        out_valid->at<float>(yy, xx) = 1;
      }
    }
  }
}

void AugmentStereo(const StereoAugmentOptions& o, Rng& rng, StereoTrainingSample* s) {
  o.Check();
  // ---- Photometric (color_transform): asymmetric with probability 0.2 (dense), else one draw on the
  // vertically stacked pair.
  if (o.photometric) {
    if (!o.sparse && rng.Bernoulli(o.asymmetric_prob)) {
      ApplyColorJitter(DrawColorJitter(o.jitter, rng), s->left);
      ApplyColorJitter(DrawColorJitter(o.jitter, rng), s->right);
    } else {
      cv::Mat stack;
      cv::vconcat(s->left, s->right, stack);
      ApplyColorJitter(DrawColorJitter(o.jitter, rng), stack);
      s->left = stack.rowRange(0, s->left.rows).clone();
      s->right = stack.rowRange(s->left.rows, stack.rows).clone();
    }
    // ---- Eraser on the right image.
    if (rng.Bernoulli(o.eraser_prob)) {
      const cv::Scalar mean = cv::mean(s->right);
      const cv::Scalar fill(static_cast<int>(mean[0]), static_cast<int>(mean[1]), static_cast<int>(mean[2]));
      const int count = static_cast<int>(rng.Int(1, 3));
      for (int k = 0; k < count; ++k) {
        const int x0 = static_cast<int>(rng.Int(0, s->right.cols)), y0 = static_cast<int>(rng.Int(0, s->right.rows));
        const int dx = static_cast<int>(rng.Int(50, 100)), dy = static_cast<int>(rng.Int(50, 100));
        const cv::Rect r = cv::Rect(x0, y0, dx, dy) & cv::Rect(0, 0, s->right.cols, s->right.rows);
        s->right(r).setTo(fill);
      }
    }
  }
  // ---- Spatial.
  const int ht = s->left.rows, wd = s->left.cols, ch = o.crop_height, cw = o.crop_width;
  const double pad = o.sparse ? 1.0 : 8.0;
  const double min_scale = std::max((ch + pad) / ht, (cw + pad) / wd);
  const double scale = std::pow(2.0, rng.Uniform(o.min_scale, o.max_scale));
  double sx = scale, sy = scale;
  if (!o.sparse && rng.Bernoulli(o.stretch_prob)) {
    sx *= std::pow(2.0, rng.Uniform(-o.max_stretch, o.max_stretch));
    sy *= std::pow(2.0, rng.Uniform(-o.max_stretch, o.max_stretch));
  }
  sx = std::max(sx, min_scale);
  sy = std::max(sy, min_scale);
  // The authors' code cannot crop an image smaller than the crop when it skips the resize; here the
  // resize is then forced.
  const bool resize = rng.Bernoulli(o.spatial_prob) || ht < ch + 5 || wd < cw + 5;
  if (resize) {
    cv::resize(s->left, s->left, cv::Size(), sx, sy, cv::INTER_LINEAR);
    cv::resize(s->right, s->right, cv::Size(), sx, sy, cv::INTER_LINEAR);
    if (o.sparse) {
      cv::Mat d, v;
      ResizeSparseDisparity(s->disparity, s->valid, sx, sy, &d, &v);
      s->disparity = d;
      s->valid = v;
    } else {
      cv::resize(s->disparity, s->disparity, cv::Size(), sx, sy, cv::INTER_LINEAR);
      s->disparity *= sx;
      // Dense: the authors recompute valid = |d| < 512 from the resized disparity; pixels that were
      // invalid before (Middlebury's inf, set to 0 on reading) stay invalid through the resized mask.
      cv::Mat was_valid;
      cv::resize(s->valid, was_valid, s->disparity.size(), 0, 0, cv::INTER_LINEAR);
      s->valid = cv::Mat(s->disparity.size(), CV_32F);
      s->disparity.forEach<float>([&](float& d, const int* p) {
        const bool ok = std::isfinite(d) && std::fabs(d) < 512 && was_valid.at<float>(p[0], p[1]) > 0.999f;
        s->valid.at<float>(p[0], p[1]) = ok ? 1.f : 0.f;
      });
    }
  }
  const int h2 = s->left.rows, w2 = s->left.cols;
  int y0, x0, y1;
  if (o.sparse) {
    y0 = static_cast<int>(std::clamp<int64_t>(rng.Int(0, h2 - ch + 20), 0, h2 - ch));
    x0 = static_cast<int>(std::clamp<int64_t>(rng.Int(-50, w2 - cw + 50), 0, w2 - cw));
    y1 = y0;
  } else if (o.yjitter) {
    y0 = static_cast<int>(rng.Int(2, std::max(3, h2 - ch - 2)));
    x0 = static_cast<int>(rng.Int(2, std::max(3, w2 - cw - 2)));
    y1 = std::clamp(y0 + static_cast<int>(rng.Int(-2, 3)), 0, h2 - ch);
  } else {
    y0 = static_cast<int>(rng.Int(0, std::max(1, h2 - ch)));
    x0 = static_cast<int>(rng.Int(0, std::max(1, w2 - cw)));
    y1 = y0;
  }
  s->left = s->left(cv::Rect(x0, y0, cw, ch)).clone();
  s->right = s->right(cv::Rect(x0, y1, cw, ch)).clone();
  s->disparity = s->disparity(cv::Rect(x0, y0, cw, ch)).clone();
  s->valid = s->valid(cv::Rect(x0, y0, cw, ch)).clone();
}

void StereoTrainingSetOptions::Check() const {
  THROW_CHECK(!root.empty()) << "StereoTrainingSetOptions.root is empty";
  THROW_CHECK(kind == "sceneflow" || kind == "kitti" || kind == "middlebury")
      << "unknown stereo dataset '" << kind << "' (sceneflow | kitti | middlebury)";
}

StereoTrainingSet::StereoTrainingSet(const StereoTrainingSetOptions& options) : options_(options) {
  options_.Check();
  const std::string& root = options_.root;
  if (!DirExists(root)) THROW_DATA_ERROR(root) << "stereo data folder does not exist";
  // The benchmarks' readers (io/stereo_datasets.h), with the authors' training choices: a Scene Flow
  // pass and split, frames still being written skipped, Middlebury without its occlusion masks.
  io::StereoDatasetOptions list;
  list.require_masks = false;
  io::StereoDataset dataset = io::StereoDataset::kSceneFlow;
  if (options_.kind == "sceneflow") {
    list.sceneflow_pass = "frames_" + options_.pass;
    list.sceneflow_split = options_.split;
    list.skip_incomplete = true;
  } else {
    dataset = options_.kind == "kitti" ? io::StereoDataset::kKitti : io::StereoDataset::kMiddlebury2014;
  }
  samples_ = io::ListStereoSamples(dataset, root, list);
  // Training samples are indexed in the order of their left image paths.
  std::sort(samples_.begin(), samples_.end(),
            [](const io::StereoSampleInfo& a, const io::StereoSampleInfo& b) { return a.left_path < b.left_path; });
}

StereoTrainingSample StereoTrainingSet::Load(int64_t index) const {
  THROW_CHECK(index >= 0 && index < size()) << "stereo sample " << index << " of " << size();
  const io::StereoSampleInfo& info = samples_[index];
  // LoadStereoSample checks the right image and the ground truth against the left image's size.
  const io::StereoSample gt = io::LoadStereoSample(info);
  StereoTrainingSample s;
  s.name = info.left_path;
  s.left = io::ReadImageRgb(info.left_path);
  s.right = io::ReadImageRgb(info.right_path);
  // Unknown ground truth is NaN; the authors' training sets use |d| < 512 (dense sets) and d > 0
  // (KITTI) as valid, and Middlebury's mask0nocc where it exists.
  s.disparity = gt.gt.clone();
  s.valid = cv::Mat(s.disparity.size(), CV_32F);
  s.disparity.forEach<float>([&](float& v, const int* p) {
    const bool valid = std::isfinite(v) && std::fabs(v) < 512;
    s.valid.at<float>(p[0], p[1]) = valid ? 1.f : 0.f;
    if (!valid) v = 0;
  });
  if (options_.kind == "middlebury" && !gt.nonocc.empty()) s.valid.setTo(0, gt.nonocc != 255);
  return s;
}

}  // namespace igev::training
