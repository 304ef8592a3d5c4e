#include "stereo/training/stereo_dataset.h"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <filesystem>

#include "io/base/check.h"
#include "io/base/file_util.h"
#include "io/base/logging.h"
#include "io/depth_io.h"
#include "io/image_io.h"

namespace igev::training {
namespace fs = std::filesystem;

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

void AugmentStereo(const StereoAugmentOptions& o, Rng& rng, StereoSample* s) {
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

void StereoDatasetOptions::Check() const {
  THROW_CHECK(!root.empty()) << "StereoDatasetOptions.root is empty";
  THROW_CHECK(kind == "sceneflow" || kind == "kitti" || kind == "middlebury")
      << "unknown stereo dataset '" << kind << "' (sceneflow | kitti | middlebury)";
}

namespace {

std::string Replace(std::string s, const std::string& from, const std::string& to) {
  const size_t p = s.rfind(from);
  if (p != std::string::npos) s.replace(p, from.size(), to);
  return s;
}

}  // namespace

StereoDataset::StereoDataset(const StereoDatasetOptions& options) : options_(options) {
  options_.Check();
  const std::string& root = options_.root;
  if (!DirExists(root)) THROW_DATA_ERROR(root) << "stereo data folder does not exist";
  int skipped = 0;
  if (options_.kind == "sceneflow") {
    const std::string frames = "frames_" + options_.pass;
    for (const auto& e : fs::recursive_directory_iterator(root, fs::directory_options::follow_directory_symlink)) {
      if (!e.is_regular_file() || e.path().extension() != ".png" || e.path().parent_path().filename() != "left") continue;
      const std::string p = e.path().string();
      const size_t fpos = p.find("/" + frames + "/");
      if (fpos == std::string::npos) continue;
      if (!options_.split.empty() && p.find("/" + frames + "/" + options_.split + "/") == std::string::npos) continue;
      std::string disp = p;
      disp.replace(fpos + 1, frames.size(), "disparity");
      disp = disp.substr(0, disp.size() - 4) + ".pfm";
      const std::string right = Replace(p, "/left/", "/right/");
      // A frame still being written (or half copied) lacks its right image or disparity: skip it.
      if (!FileExists(right) || !FileExists(disp)) {
        ++skipped;
        continue;
      }
      left_.push_back(p);
      right_.push_back(right);
      disparity_.push_back(disp);
    }
  } else if (options_.kind == "kitti") {
    const struct { const char* l; const char* r; const char* d; } sets[] = {{"image_2", "image_3", "disp_occ_0"},
                                                                          {"colored_0", "colored_1", "disp_occ"}};
    for (const auto& set : sets) {
      for (const std::string& base : {JoinPath(root, "training"), root}) {
        const std::string ldir = JoinPath(base, set.l);
        if (!DirExists(ldir)) continue;
        for (const auto& e : fs::directory_iterator(ldir)) {
          const std::string name = e.path().filename().string();
          if (name.size() < 7 || name.substr(name.size() - 7) != "_10.png") continue;
          left_.push_back(e.path().string());
          right_.push_back(JoinPath(JoinPath(base, set.r), name));
          disparity_.push_back(JoinPath(JoinPath(base, set.d), name));
        }
        break;
      }
    }
  } else {
    for (const auto& e : fs::recursive_directory_iterator(root, fs::directory_options::follow_directory_symlink)) {
      if (!e.is_regular_file() || e.path().filename() != "im0.png") continue;
      const fs::path dir = e.path().parent_path();
      if (!fs::exists(dir / "disp0GT.pfm")) continue;
      left_.push_back(e.path().string());
      right_.push_back((dir / "im1.png").string());
      disparity_.push_back((dir / "disp0GT.pfm").string());
    }
  }
  if (skipped > 0) {
    LOG_WARNING << root << ": skipped " << skipped << " frames without a right image or disparity";
  }
  // Directory iteration order is unspecified: sort all three lists together by the left path.
  std::vector<size_t> order(left_.size());
  for (size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::sort(order.begin(), order.end(), [&](size_t a, size_t b) { return left_[a] < left_[b]; });
  std::vector<std::string> l, r, d;
  for (size_t i : order) l.push_back(left_[i]), r.push_back(right_[i]), d.push_back(disparity_[i]);
  left_ = l, right_ = r, disparity_ = d;
  if (left_.empty()) {
    THROW_DATA_ERROR(root) << "no " << options_.kind << " stereo pairs found"
                           << (options_.kind == "sceneflow" ? " (expected .../frames_" + options_.pass + "/" +
                                                                  options_.split + "/.../left/*.png)"
                                                            : "");
  }
}

StereoSample StereoDataset::Load(int64_t index) const {
  THROW_CHECK(index >= 0 && index < size()) << "stereo sample " << index << " of " << size();
  StereoSample s;
  s.name = left_[index];
  s.left = io::ReadImageRgb(left_[index]);
  s.right = io::ReadImageRgb(right_[index]);
  if (s.left.size() != s.right.size()) {
    THROW_DATA_ERROR(right_[index]) << "right image is " << s.right.cols << "x" << s.right.rows << ", the left "
                                    << s.left.cols << "x" << s.left.rows;
  }
  const std::string& dpath = disparity_[index];
  if (options_.kind == "kitti") {
    const cv::Mat raw = io::ReadImage16(dpath);
    raw.convertTo(s.disparity, CV_32F, 1.0 / 256.0);
    s.valid = cv::Mat(s.disparity.size(), CV_32F);
    cv::Mat pos = s.disparity > 0;
    pos.convertTo(s.valid, CV_32F, 1.0 / 255.0);
  } else {
    cv::Mat d = io::ReadPfm(dpath);
    if (d.channels() == 3) {
      cv::Mat ch[3];
      cv::split(d, ch);
      d = ch[0];
    }
    s.disparity = d;
    s.valid = cv::Mat(d.size(), CV_32F);
    d.forEach<float>([&](float& v, const int* p) {
      s.valid.at<float>(p[0], p[1]) = std::isfinite(v) && std::fabs(v) < 512 ? 1.f : 0.f;
    });
    s.disparity.setTo(0, s.valid == 0);
    if (options_.kind == "middlebury") {
      const std::string nocc = JoinPath(fs::path(dpath).parent_path().string(), "mask0nocc.png");
      if (FileExists(nocc)) {
        const cv::Mat m = io::ReadImageGray(nocc);
        if (m.size() != d.size()) THROW_DATA_ERROR(nocc) << "mask size differs from the disparity's";
        s.valid.setTo(0, m != 255);
      }
    }
  }
  if (s.disparity.size() != s.left.size()) {
    THROW_DATA_ERROR(dpath) << "disparity is " << s.disparity.cols << "x" << s.disparity.rows << ", the image "
                            << s.left.cols << "x" << s.left.rows;
  }
  return s;
}

}  // namespace igev::training
