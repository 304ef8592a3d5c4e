#include "mvs/training/dtu_dataset.h"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "io/base/check.h"
#include "io/base/file_util.h"
#include "io/depth_io.h"
#include "io/image_io.h"
#include "io/mvsnet_io.h"

namespace igev::training {
namespace {

std::string Format(const char* fmt, int a) {
  char buf[64];
  std::snprintf(buf, sizeof(buf), fmt, a);
  return buf;
}

std::vector<std::string> ReadScanList(const std::string& path) {
  std::ifstream in = OpenInputFile(path, false);
  std::vector<std::string> scans;
  std::string line;
  while (std::getline(in, line)) {
    std::istringstream ss(line);
    std::string name;
    if (ss >> name) scans.push_back(name);
  }
  if (scans.empty()) THROW_DATA_ERROR(path) << "the scan list is empty";
  return scans;
}

}  // namespace

void DtuTrainOptions::Check() const {
  THROW_CHECK(!root.empty()) << "DtuTrainOptions.root is empty";
  THROW_CHECK_GE(num_views, 2) << "DtuTrainOptions.num_views";
  THROW_CHECK_GT(intrinsics_scale, 0.0) << "DtuTrainOptions.intrinsics_scale";
  THROW_CHECK(min_scale > 0 && min_scale <= max_scale) << "DtuTrainOptions: need 0 < min_scale <= max_scale";
  THROW_CHECK(max_range_widening >= 0) << "DtuTrainOptions: max_range_widening must be >= 0";
  THROW_CHECK(min_zoom > 0 && min_zoom <= max_zoom && max_zoom <= 1)
      << "DtuTrainOptions: need 0 < min_zoom <= max_zoom <= 1, not " << min_zoom << " .. " << max_zoom;
  THROW_CHECK(crop_height >= 0 && crop_width >= 0 && crop_height % 32 == 0 && crop_width % 32 == 0)
      << "DtuTrainOptions: crop " << crop_height << "x" << crop_width << " must be multiples of 32";
  THROW_CHECK((crop_height == 0) == (crop_width == 0)) << "DtuTrainOptions: give both crop sizes or neither";
}

cv::Mat PrepareGroundTruthMap(const cv::Mat& map, int width, int height, const std::string& source) {
  if (map.cols == width && map.rows == height) return map;
  const int half_w = map.cols / 2, half_h = map.rows / 2;
  if (half_w < width || half_h < height) {
    THROW_DATA_ERROR(source) << "ground-truth map is " << map.cols << "x" << map.rows << ", neither the image size "
                             << width << "x" << height << " nor at least twice it (dtu_yao.py's 1600x1200 layout)";
  }
  cv::Mat half(half_h, half_w, map.type());
  const size_t elem = map.elemSize();
  for (int y = 0; y < half_h; ++y) {
    const uint8_t* src = map.ptr<uint8_t>(2 * y);
    uint8_t* dst = half.ptr<uint8_t>(y);
    for (int x = 0; x < half_w; ++x) std::memcpy(dst + x * elem, src + 2 * x * elem, elem);
  }
  const int x0 = (half_w - width) / 2, y0 = (half_h - height) / 2;
  return half(cv::Rect(x0, y0, width, height)).clone();
}

DtuTrainDataset::DtuTrainDataset(const DtuTrainOptions& options) : options_(options) {
  options_.Check();
  const std::string& root = options_.root;
  if (!DirExists(root)) THROW_DATA_ERROR(root) << "MVS training data folder does not exist";
  if (!options_.list_file.empty()) {
    scans_ = ReadScanList(options_.list_file);
  } else if (FileExists(JoinPath(root, "scans.txt"))) {
    scans_ = ReadScanList(JoinPath(root, "scans.txt"));
  } else {
    const std::string rect = JoinPath(root, "Rectified");
    if (!DirExists(rect)) THROW_DATA_ERROR(root) << "no Rectified/ folder (DTU training layout expected)";
    for (const auto& e : std::filesystem::directory_iterator(rect)) {
      const std::string name = e.path().filename().string();
      if (e.is_directory() && name.size() > 6 && name.substr(name.size() - 6) == "_train") {
        scans_.push_back(name.substr(0, name.size() - 6));
      }
    }
    std::sort(scans_.begin(), scans_.end());
    if (scans_.empty()) THROW_DATA_ERROR(rect) << "no {scan}_train folders";
  }
  if (options_.lights.empty()) {
    // Detect the lights from the first scan's first view.
    const std::string pair0 = JoinPath(root, options_.cameras_folder + "/" + scans_[0] + "_train/pair.txt");
    const std::vector<io::ViewPair> p0 =
        io::ReadPairFile(FileExists(pair0) ? pair0 : JoinPath(root, options_.cameras_folder + "/pair.txt"));
    if (p0.empty()) THROW_DATA_ERROR(pair0) << "no views";
    for (int l = 0; l < 64; ++l) {
      if (FileExists(ImagePath(scans_[0], p0[0].ref_id, l))) options_.lights.push_back(l);
    }
    if (options_.lights.empty()) {
      THROW_DATA_ERROR(ImagePath(scans_[0], p0[0].ref_id, 0)) << "no image of any light 0..63 found";
    }
  }
  const std::string shared_pair = JoinPath(root, options_.cameras_folder + "/pair.txt");
  for (int s = 0; s < static_cast<int>(scans_.size()); ++s) {
    const std::string own_pair = JoinPath(root, options_.cameras_folder + "/" + scans_[s] + "_train/pair.txt");
    const std::string pair_path = FileExists(own_pair) ? own_pair : shared_pair;
    const std::vector<io::ViewPair> pairs = io::ReadPairFile(pair_path);
    for (int light : options_.lights) {
      for (const io::ViewPair& p : pairs) {
        if (static_cast<int>(p.sources.size()) < options_.num_views - 1) continue;
        Entry e;
        e.scan = s;
        e.light = light;
        e.ref = p.ref_id;
        for (const auto& [id, score] : p.sources) e.sources.push_back(id);
        samples_.push_back(std::move(e));
      }
    }
  }
  if (samples_.empty()) {
    THROW_DATA_ERROR(root) << "no training samples: no reference view has " << options_.num_views - 1 << " sources";
  }
}

std::string DtuTrainDataset::ImagePath(const std::string& scan, int vid, int light) const {
  return JoinPath(options_.root, "Rectified/" + scan + "_train/" + Format("rect_%03d_", vid + 1) +
                                     std::to_string(light) + "_r5000.png");
}

void DtuTrainDataset::ZoomOut(Rng& rng, MvsSample* sample) const {
  const int width = sample->images[0].cols, height = sample->images[0].rows;
  // The smallest zoom at which the crop still fits (no crop: any).
  double lowest = options_.min_zoom;
  if (options_.crop_height > 0) {
    lowest = std::max({lowest, static_cast<double>(options_.crop_width) / width,
                       static_cast<double>(options_.crop_height) / height});
  }
  // A crop that needs more pixels than max_zoom leaves gets the smallest zoom that still fits it.
  const double highest = std::max(options_.max_zoom, lowest);
  if (lowest >= 1) return;
  const double zoom = std::exp(rng.Uniform(std::log(lowest), std::log(highest)));
  const cv::Size size(std::max(static_cast<int>(std::lround(width * zoom)), options_.crop_width),
                      std::max(static_cast<int>(std::lround(height * zoom)), options_.crop_height));
  const double zx = static_cast<double>(size.width) / width, zy = static_cast<double>(size.height) / height;
  for (size_t i = 0; i < sample->images.size(); ++i) {
    cv::Mat resized;
    cv::resize(sample->images[i], resized, size, 0, 0, cv::INTER_AREA);
    sample->images[i] = resized;
    // Pixel centres: x' + 0.5 = (x + 0.5) z, as cv::resize maps them.
    Eigen::Matrix3d& k = sample->intrinsics[i];
    k.row(0) *= zx;
    k.row(1) *= zy;
    k(0, 2) += 0.5 * zx - 0.5;
    k(1, 2) += 0.5 * zy - 0.5;
  }
  // The source pixel nearest to each pixel centre (ties: the lower one) keeps depths unblended across edges.
  cv::Mat depth, mask;
  cv::resize(sample->depth, depth, size, 0, 0, cv::INTER_NEAREST_EXACT);
  cv::resize(sample->mask, mask, size, 0, 0, cv::INTER_NEAREST_EXACT);
  sample->depth = depth;
  sample->mask = mask;
}

MvsSample DtuTrainDataset::Load(int64_t index, Rng* rng) const {
  THROW_CHECK(index >= 0 && index < size()) << "sample " << index << " of " << size();
  const Entry& e = samples_[index];
  const std::string& scan = scans_[e.scan];
  const std::string& root = options_.root;
  const int num_src = options_.num_views - 1;
  std::vector<int> view_ids = {e.ref};
  MvsSample sample;
  if (rng != nullptr && options_.robust) {
    for (int i : rng->Sample(static_cast<int>(e.sources.size()), num_src)) view_ids.push_back(e.sources[i]);
    sample.scale = rng->Uniform(options_.min_scale, options_.max_scale);
  } else {
    for (int i = 0; i < num_src; ++i) view_ids.push_back(e.sources[i]);
  }
  sample.name = scan + "/light" + std::to_string(e.light) + "/view" + std::to_string(e.ref);
  for (size_t i = 0; i < view_ids.size(); ++i) {
    const int vid = view_ids[i];
    const std::string image_path = ImagePath(scan, vid, e.light);
    cv::Mat image = io::ReadImageRgb(image_path);
    if (!sample.images.empty() && image.size() != sample.images[0].size()) {
      THROW_DATA_ERROR(image_path) << "image is " << image.cols << "x" << image.rows << ", the reference is "
                                   << sample.images[0].cols << "x" << sample.images[0].rows;
    }
    if (rng != nullptr && options_.color_jitter) {
      ApplyColorJitter(DrawColorJitter(options_.jitter, *rng), image);
    }
    const std::string cam_path = JoinPath(root, options_.cameras_folder + "/" + scan + "_train/" + Format("%08d_cam.txt", vid));
    const io::MvsnetCamera cam = io::ReadMvsnetCamera(cam_path);
    Eigen::Matrix3d k = cam.intrinsic;
    k.topRows(2) *= options_.intrinsics_scale;
    if (!(k(0, 2) > 0 && k(0, 2) < image.cols && k(1, 2) > 0 && k(1, 2) < image.rows)) {
      THROW_DATA_ERROR(cam_path) << "principal point (" << k(0, 2) << ", " << k(1, 2) << ") after scaling K by "
                                 << options_.intrinsics_scale << " is outside the " << image.cols << "x" << image.rows
                                 << " image: wrong intrinsics scale for this data?";
    }
    Eigen::Matrix4d ext = cam.extrinsic;
    ext.block<3, 1>(0, 3) *= sample.scale;
    if (i == 0) {
      sample.depth_min = cam.depth_min() * sample.scale;
      sample.depth_max = cam.depth_max() * sample.scale;
      if (!(sample.depth_min > 0 && sample.depth_max > sample.depth_min)) {
        THROW_DATA_ERROR(cam_path) << "depth range " << cam.depth_min() << " .. " << cam.depth_max()
                                   << " is not 0 < min < max";
      }
    }
    sample.images.push_back(image);
    sample.intrinsics.push_back(k);
    sample.extrinsics.push_back(ext);
  }
  if (rng != nullptr && options_.robust && options_.max_range_widening > 0) {
    const double inv_near = 1.0 / sample.depth_min, inv_far = 1.0 / sample.depth_max;
    const double span = inv_near - inv_far;
    const double near = inv_near + rng->Uniform(0, options_.max_range_widening) * span;
    const double far = std::max(inv_far - rng->Uniform(0, options_.max_range_widening) * span, 0.25 * inv_far);
    sample.depth_min = 1.0 / near;
    sample.depth_max = 1.0 / far;
  }
  const int width = sample.images[0].cols, height = sample.images[0].rows;
  const std::string depth_dir = JoinPath(root, options_.depth_folder + "/" + scan);
  const std::string depth_path = JoinPath(depth_dir, Format("depth_map_%04d.pfm", e.ref));
  cv::Mat depth = io::ReadPfm(depth_path);
  if (depth.channels() != 1) THROW_DATA_ERROR(depth_path) << "depth map must have 1 channel";
  depth = PrepareGroundTruthMap(depth, width, height, depth_path) * sample.scale;
  const std::string mask_path = JoinPath(depth_dir, Format("depth_visual_%04d.png", e.ref));
  cv::Mat mask;
  if (FileExists(mask_path)) {
    const cv::Mat m = PrepareGroundTruthMap(io::ReadImageGray(mask_path), width, height, mask_path);
    cv::Mat m32;
    m.convertTo(m32, CV_32F);
    mask = (m32 > options_.mask_threshold);
  } else {
    mask = depth > 0;
  }
  mask.convertTo(sample.mask, CV_32F, 1.0 / 255.0);
  // Pixels the mask calls valid must have a usable depth (the loss inverts it).
  sample.mask.setTo(0, ~(depth > 0));
  sample.depth = depth;

  if (rng != nullptr && options_.robust && options_.min_zoom < 1) ZoomOut(*rng, &sample);
  if (options_.crop_height > 0) {
    const int ch = options_.crop_height, cw = options_.crop_width;
    const int width = sample.images[0].cols, height = sample.images[0].rows;  // after the zoom
    if (ch > height || cw > width) {
      THROW_DATA_ERROR(JoinPath(root, "Rectified/" + scan + "_train")) << "crop " << ch << "x" << cw << " is larger than the images (" << height
                                               << "x" << width << ")";
    }
    int x0 = (width - cw) / 2 / 4 * 4, y0 = (height - ch) / 2 / 4 * 4;
    if (rng != nullptr) {
      x0 = static_cast<int>(rng->Int(0, (width - cw) / 4 + 1)) * 4;
      y0 = static_cast<int>(rng->Int(0, (height - ch) / 4 + 1)) * 4;
    }
    const cv::Rect roi(x0, y0, cw, ch);
    for (size_t i = 0; i < sample.images.size(); ++i) {
      sample.images[i] = sample.images[i](roi).clone();
      sample.intrinsics[i](0, 2) -= x0;
      sample.intrinsics[i](1, 2) -= y0;
    }
    sample.depth = sample.depth(roi).clone();
    sample.mask = sample.mask(roi).clone();
  }
  return sample;
}

}  // namespace igev::training
