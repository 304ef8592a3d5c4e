#include "io/stereo_datasets.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <sstream>

#include "io/base/check.h"
#include "io/base/logging.h"
#include "io/base/string_util.h"
#include "io/base/file_util.h"
#include "io/depth_io.h"
#include "io/image_io.h"

namespace igev::io {
namespace fs = std::filesystem;
namespace {

constexpr float kNaNf = std::numeric_limits<float>::quiet_NaN();

std::string Join(const std::string& a, const std::string& b) { return JoinPath(a, b); }

// Sub-directories of `dir`, sorted by name.
std::vector<std::string> SubDirs(const std::string& dir) {
  std::vector<std::string> names;
  std::error_code ec;
  for (fs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
    if (it->is_directory(ec)) names.push_back(it->path().filename().string());
  }
  std::sort(names.begin(), names.end());
  return names;
}

void RequireDir(const std::string& root) {
  if (!DirExists(root)) {
    if (FileExists(root)) THROW_DATA_ERROR(root) << "is a file, expected a dataset folder";
    THROW_DATA_ERROR(root) << "dataset folder does not exist";
  }
}

void RequireFile(const std::string& path, const std::string& what) {
  if (!FileExists(path)) THROW_DATA_ERROR(path) << what << " does not exist";
}

std::string OptionalFile(const std::string& path) { return FileExists(path) ? path : std::string(); }

// Round-up of a disparity bound for a listing entry.
double MaxDispFromNdisp(int ndisp) { return ndisp > 0 ? ndisp - 1.0 : 0.0; }

// --- KITTI --------------------------------------------------------------------------------------

struct KittiLayout {
  const char* tag;
  const char* left;
  const char* right;
  const char* occ;
  const char* noc;
};
constexpr KittiLayout kKitti2015 = {"kitti2015", "image_2", "image_3", "disp_occ_0", "disp_noc_0"};
constexpr KittiLayout kKitti2012 = {"kitti2012", "colored_0", "colored_1", "disp_occ", "disp_noc"};

void ListKittiFolder(const std::string& training, const KittiLayout& layout, std::vector<StereoSampleInfo>* out) {
  const std::string left_dir = Join(training, layout.left), right_dir = Join(training, layout.right),
                    occ_dir = Join(training, layout.occ), noc_dir = Join(training, layout.noc);
  if (!DirExists(left_dir) || !DirExists(occ_dir)) return;
  std::vector<std::string> frames;
  std::error_code ec;
  for (fs::directory_iterator it(occ_dir, ec), end; !ec && it != end; it.increment(ec)) {
    const std::string file = it->path().filename().string();
    // Only frame 10 of each sequence has GT (the *_11 images are the flow partner).
    if (file.size() > 7 && file.compare(file.size() - 7, 7, "_10.png") == 0) frames.push_back(file);
  }
  std::sort(frames.begin(), frames.end());
  for (const std::string& file : frames) {
    StereoSampleInfo info;
    info.name = std::string(layout.tag) + "_" + file.substr(0, file.size() - 4);
    info.left_path = Join(left_dir, file);
    info.right_path = Join(right_dir, file);
    info.gt_path = Join(occ_dir, file);
    info.gt_format = StereoGtFormat::kPng16;
    info.gt_scale = 256;
    info.gt_noc_path = OptionalFile(Join(noc_dir, file));
    RequireFile(info.left_path, "KITTI left image");
    RequireFile(info.right_path, "KITTI right image");
    out->push_back(info);
  }
}

std::vector<StereoSampleInfo> ListKitti(const std::string& root) {
  std::vector<StereoSampleInfo> samples;
  for (const std::string& training :
       {root, Join(root, "training"), Join(root, "data_scene_flow/training"), Join(root, "data_stereo_flow/training"),
        Join(root, "data_scene_flow/testing/training")}) {
    if (!DirExists(training)) continue;
    const size_t before = samples.size();
    ListKittiFolder(training, kKitti2015, &samples);
    ListKittiFolder(training, kKitti2012, &samples);
    if (samples.size() > before && training == root) break;  // the root itself is a training folder
  }
  return samples;
}

// --- Middlebury 2014 ------------------------------------------------------------------------------

bool IsMiddlebury2014Scene(const std::string& dir) {
  return FileExists(Join(dir, "im0.png")) && FileExists(Join(dir, "disp0GT.pfm"));
}

std::vector<StereoSampleInfo> ListMiddlebury2014(const std::string& root, const StereoDatasetOptions& options) {
  std::vector<std::string> scene_dirs;
  auto collect = [&](const std::string& base) {
    if (IsMiddlebury2014Scene(base)) {
      scene_dirs.push_back(base);
      return;
    }
    for (const std::string& name : SubDirs(base)) {
      if (IsMiddlebury2014Scene(Join(base, name))) scene_dirs.push_back(Join(base, name));
    }
  };
  collect(root);
  if (scene_dirs.empty()) collect(Join(root, "training" + options.middlebury_split));
  std::vector<StereoSampleInfo> samples;
  for (const std::string& dir : scene_dirs) {
    StereoSampleInfo info;
    info.name = fs::path(dir).filename().string();
    info.left_path = Join(dir, "im0.png");
    info.right_path = Join(dir, "im1.png");
    info.gt_path = Join(dir, "disp0GT.pfm");
    info.gt_format = StereoGtFormat::kPfm;
    RequireFile(info.right_path, "Middlebury right image");
    const std::string mask = Join(dir, "mask0nocc.png");
    if (FileExists(mask)) {
      info.nonocc_mask_path = mask;
    } else if (options.require_masks) {
      THROW_DATA_ERROR(mask) << "Middlebury 2014 non-occlusion mask does not exist (evaluate_stereo.py requires "
                                "it; pass require_masks = false to evaluate on all pixels only)";
    }
    const std::string calib = Join(dir, "calib.txt");
    if (FileExists(calib)) {
      info.calib_path = calib;
      info.max_disparity = MaxDispFromNdisp(ReadBenchmarkCalib(calib).ndisp);
    }
    samples.push_back(info);
  }
  return samples;
}

// --- Middlebury 2001-2006 -----------------------------------------------------------------------

double Middlebury2005Scale(const std::string& left_path, const StereoDatasetOptions& options) {
  if (options.middlebury2005_scale > 0) return options.middlebury2005_scale;
  const int width = ReadImageSize(left_path).width;
  if (width >= 1000) return 1;
  if (width >= 550) return 2;
  return 3;
}

std::vector<StereoSampleInfo> ListMiddlebury2001(const std::string& root, const StereoDatasetOptions& options) {
  std::vector<std::string> scene_dirs = {root};
  for (const std::string& name : SubDirs(root)) scene_dirs.push_back(Join(root, name));
  std::vector<StereoSampleInfo> samples;
  for (const std::string& dir : scene_dirs) {
    const std::string scene = fs::path(dir).filename().string();
    if (FileExists(Join(dir, "imL.png")) && FileExists(Join(dir, "groundtruth.png"))) {
      // Scharstein & Szeliski 2002/2003 ("v2").
      StereoSampleInfo info;
      info.name = scene;
      info.left_path = Join(dir, "imL.png");
      info.right_path = Join(dir, "imR.png");
      info.gt_path = Join(dir, "groundtruth.png");
      info.gt_format = StereoGtFormat::kPng8;
      info.calib_path = Join(dir, "info.txt");
      RequireFile(info.right_path, "Middlebury v2 right image");
      RequireFile(info.calib_path, "Middlebury v2 info.txt (GT scale)");
      const MiddleburyV2Info v2 = ReadMiddleburyV2Info(info.calib_path);
      info.gt_scale = v2.scale;
      // ndisp is the search range of the benchmark, not a strict bound: venus's GT reaches 19.125 px
      // inside all.png with ndisp 19, so the bound is ndisp itself rather than ndisp − 1.
      info.max_disparity = v2.ndisp;
      for (auto [file, field] : {std::pair<const char*, std::string*>{"nonocc.png", &info.nonocc_mask_path},
                                 std::pair<const char*, std::string*>{"all.png", &info.all_mask_path}}) {
        const std::string path = Join(dir, file);
        if (FileExists(path)) {
          *field = path;
        } else if (options.require_masks) {
          THROW_DATA_ERROR(path) << "Middlebury v2 evaluation mask does not exist (pass require_masks = false "
                                    "to evaluate every pixel with GT)";
        }
      }
      samples.push_back(info);
    } else if (FileExists(Join(dir, "view1.png")) && FileExists(Join(dir, "disp1.png"))) {
      // Scharstein & Pal 2007, Hirschmüller & Scharstein 2007: views 1 and 5.
      StereoSampleInfo info;
      info.name = scene;
      info.left_path = Join(dir, "view1.png");
      info.right_path = Join(dir, "view5.png");
      info.gt_path = Join(dir, "disp1.png");
      info.gt_format = StereoGtFormat::kPng8;
      RequireFile(info.right_path, "Middlebury 2005/2006 right image (view5.png)");
      info.gt_scale = Middlebury2005Scale(info.left_path, options);
      info.max_disparity = 255.0 / info.gt_scale;  // the 8-bit encoding bounds it
      samples.push_back(info);
    }
  }
  return samples;
}

// --- ETH3D --------------------------------------------------------------------------------------

std::vector<StereoSampleInfo> ListEth3d(const std::string& root) {
  // (image folder, GT folder) pairs: the flat layout, then the benchmark's split layout.
  std::vector<std::pair<std::string, std::string>> dirs;
  for (const std::string& name : SubDirs(root)) dirs.emplace_back(Join(root, name), Join(root, name));
  const std::string split_images = Join(root, "two_view_training"), split_gt = Join(root, "two_view_training_gt");
  for (const std::string& name : SubDirs(split_images)) {
    dirs.emplace_back(Join(split_images, name), Join(split_gt, name));
  }
  std::vector<StereoSampleInfo> samples;
  for (const auto& [image_dir, gt_dir] : dirs) {
    if (!FileExists(Join(image_dir, "im0.png"))) continue;
    std::string gt = Join(gt_dir, "disp0GT.pfm");
    if (!FileExists(gt)) gt = Join(gt_dir, "disp0.pfm");
    if (!FileExists(gt)) continue;  // a test pair (no public GT)
    StereoSampleInfo info;
    info.name = fs::path(image_dir).filename().string();
    info.left_path = Join(image_dir, "im0.png");
    info.right_path = Join(image_dir, "im1.png");
    info.gt_path = gt;
    info.gt_format = StereoGtFormat::kPfm;
    info.nonocc_mask_path = OptionalFile(Join(gt_dir, "mask0nocc.png"));
    info.calib_path = OptionalFile(Join(image_dir, "calib.txt"));
    RequireFile(info.right_path, "ETH3D right image");
    if (!info.calib_path.empty()) {
      const MiddleburyCalib calib = ReadBenchmarkCalib(info.calib_path);
      // ETH3D writes the image width as ndisp, which bounds nothing useful.
      if (calib.ndisp > 0 && calib.ndisp < calib.width / 2) info.max_disparity = MaxDispFromNdisp(calib.ndisp);
    }
    samples.push_back(info);
  }
  return samples;
}

// --- Scene Flow ---------------------------------------------------------------------------------

// The pass folders of a Scene Flow root: root/<pass>, or else every <pass> folder below root (the
// authors' FlyingThings3D/, Monkaa/ and Driving/ side by side under one root).
std::vector<std::string> SceneFlowPassDirs(const std::string& root, const std::string& pass) {
  if (DirExists(Join(root, pass))) return {Join(root, pass)};
  std::vector<std::string> dirs;
  std::error_code ec;
  for (fs::recursive_directory_iterator it(root, fs::directory_options::follow_directory_symlink, ec), end;
       !ec && it != end; it.increment(ec)) {
    if (it->is_directory() && it->path().filename() == pass) {
      dirs.push_back(it->path().string());
      it.disable_recursion_pending();
    }
  }
  std::sort(dirs.begin(), dirs.end());
  return dirs;
}

std::vector<StereoSampleInfo> ListSceneFlow(const std::string& root, const StereoDatasetOptions& options) {
  std::string pass = options.sceneflow_pass;
  std::vector<std::string> pass_dirs;
  if (pass.empty()) {
    // finalpass when there is one (the authors' choice), else cleanpass.
    pass_dirs = SceneFlowPassDirs(root, "frames_finalpass");
    pass = pass_dirs.empty() ? "frames_cleanpass" : "frames_finalpass";
  }
  if (pass_dirs.empty()) pass_dirs = SceneFlowPassDirs(root, pass);
  if (pass_dirs.empty()) THROW_DATA_ERROR(Join(root, pass)) << "Scene Flow image pass folder does not exist";
  std::vector<StereoSampleInfo> samples;
  int skipped = 0;
  for (const std::string& pass_dir : pass_dirs) {
    // Names start with the subset's folder below root ("Monkaa_") when the pass is not root/<pass>.
    const std::string subset = fs::path(pass_dir).parent_path().lexically_relative(root).generic_string();
    std::string prefix;
    if (subset != "." && !subset.empty()) {
      for (const fs::path& part : fs::path(subset)) prefix += part.string() + "_";
    }
    const std::string disparity_dir = Join(fs::path(pass_dir).parent_path().string(), "disparity");
    std::vector<std::string> lefts;
    std::error_code ec;
    for (fs::recursive_directory_iterator it(pass_dir, ec), end; !ec && it != end; it.increment(ec)) {
      const fs::path& p = it->path();
      if (p.extension() == ".png" && p.parent_path().filename() == "left") {
        const std::string rel = p.lexically_relative(pass_dir).generic_string();
        if (options.sceneflow_split.empty() || rel.rfind(options.sceneflow_split + "/", 0) == 0) lefts.push_back(rel);
      }
    }
    std::sort(lefts.begin(), lefts.end());
    for (const std::string& rel : lefts) {
      const fs::path rel_path(rel);
      StereoSampleInfo info;
      // TRAIN/A/0000/left/0006.png -> TRAIN_A_0000_0006
      std::string name = prefix;
      for (const fs::path& part : rel_path.parent_path().parent_path()) name += part.string() + "_";
      info.name = name + rel_path.stem().string();
      info.left_path = Join(pass_dir, rel);
      info.right_path =
          Join(pass_dir, (rel_path.parent_path().parent_path() / "right" / rel_path.filename()).generic_string());
      info.gt_path = Join(disparity_dir, fs::path(rel).replace_extension(".pfm").generic_string());
      info.gt_format = StereoGtFormat::kSceneFlowPfm;
      if (options.skip_incomplete && (!FileExists(info.right_path) || !FileExists(info.gt_path))) {
        ++skipped;
        continue;
      }
      RequireFile(info.right_path, "Scene Flow right image");
      RequireFile(info.gt_path, "Scene Flow disparity");
      samples.push_back(info);
    }
  }
  if (skipped > 0) LOG_WARNING << root << ": skipped " << skipped << " frames without a right image or disparity";
  return samples;
}

void CheckSize(const cv::Mat& map, const cv::Size& size, const std::string& path, const std::string& against) {
  if (map.size() != size) {
    THROW_DATA_ERROR(path) << "size " << map.cols << "x" << map.rows << " differs from " << against << " ("
                           << size.width << "x" << size.height << ")";
  }
}

}  // namespace

std::string StereoDatasetName(StereoDataset dataset) {
  switch (dataset) {
    case StereoDataset::kKitti: return "kitti";
    case StereoDataset::kMiddlebury2014: return "middlebury2014";
    case StereoDataset::kMiddlebury2001: return "middlebury2001";
    case StereoDataset::kEth3d: return "eth3d";
    case StereoDataset::kSceneFlow: return "sceneflow";
  }
  return "unknown";
}

StereoDataset ParseStereoDataset(const std::string& name) {
  for (StereoDataset d : {StereoDataset::kKitti, StereoDataset::kMiddlebury2014, StereoDataset::kMiddlebury2001,
                          StereoDataset::kEth3d, StereoDataset::kSceneFlow}) {
    if (StereoDatasetName(d) == name) return d;
  }
  THROW_CHECK(false) << "unknown stereo dataset '" << name
                     << "' (known: kitti, middlebury2014, middlebury2001, eth3d, sceneflow)";
  return StereoDataset::kKitti;
}

void StereoDatasetOptions::Check() const {
  THROW_CHECK(sceneflow_pass.empty() || sceneflow_pass == "frames_finalpass" || sceneflow_pass == "frames_cleanpass")
      << "sceneflow_pass must be frames_finalpass or frames_cleanpass, got '" << sceneflow_pass << "'";
  THROW_CHECK(middlebury_split == "Q" || middlebury_split == "H" || middlebury_split == "F")
      << "middlebury_split must be Q, H or F, got '" << middlebury_split << "'";
  THROW_CHECK(sceneflow_split.find('/') == std::string::npos)
      << "sceneflow_split must be one folder name (TRAIN, TEST) or empty, got '" << sceneflow_split << "'";
  THROW_CHECK(std::isfinite(middlebury2005_scale) && middlebury2005_scale >= 0)
      << "middlebury2005_scale must be >= 0, got " << middlebury2005_scale;
}

std::vector<StereoSampleInfo> ListStereoSamples(StereoDataset dataset, const std::string& root,
                                                const StereoDatasetOptions& options) {
  options.Check();
  RequireDir(root);
  std::vector<StereoSampleInfo> samples;
  switch (dataset) {
    case StereoDataset::kKitti: samples = ListKitti(root); break;
    case StereoDataset::kMiddlebury2014: samples = ListMiddlebury2014(root, options); break;
    case StereoDataset::kMiddlebury2001: samples = ListMiddlebury2001(root, options); break;
    case StereoDataset::kEth3d: samples = ListEth3d(root); break;
    case StereoDataset::kSceneFlow: samples = ListSceneFlow(root, options); break;
  }
  if (samples.empty()) {
    THROW_DATA_ERROR(root) << "no " << StereoDatasetName(dataset)
                           << " pair with ground truth found (see io/stereo_datasets.h for the layouts)";
  }
  std::sort(samples.begin(), samples.end(),
            [](const StereoSampleInfo& a, const StereoSampleInfo& b) { return a.name < b.name; });
  for (size_t i = 1; i < samples.size(); ++i) {
    if (samples[i].name == samples[i - 1].name) {
      THROW_DATA_ERROR(root) << "two pairs share the name '" << samples[i].name << "' ("
                             << samples[i - 1].left_path << ", " << samples[i].left_path << ")";
    }
  }
  return samples;
}

cv::Mat ReadKittiDisparity(const std::string& path) {
  const cv::Mat raw = ReadImage16(path);
  cv::Mat disp(raw.size(), CV_32FC1);
  for (int r = 0; r < raw.rows; ++r) {
    const uint16_t* in = raw.ptr<uint16_t>(r);
    float* out = disp.ptr<float>(r);
    for (int c = 0; c < raw.cols; ++c) out[c] = in[c] == 0 ? kNaNf : static_cast<float>(in[c]) / 256.0f;
  }
  return disp;
}

cv::Mat ReadMiddleburyPngDisparity(const std::string& path, double scale) {
  if (!(scale > 0) || !std::isfinite(scale)) THROW_DATA_ERROR(path) << "bad disparity scale " << scale;
  const cv::Mat raw = ReadImageGray(path);
  cv::Mat disp(raw.size(), CV_32FC1);
  for (int r = 0; r < raw.rows; ++r) {
    const uint8_t* in = raw.ptr<uint8_t>(r);
    float* out = disp.ptr<float>(r);
    for (int c = 0; c < raw.cols; ++c) {
      out[c] = in[c] == 0 ? kNaNf : static_cast<float>(in[c] / scale);
    }
  }
  return disp;
}

cv::Mat ReadPfmDisparity(const std::string& path, float invalid_at) {
  cv::Mat map = ReadPfm(path);
  if (map.channels() == 3) {
    cv::Mat first;
    cv::extractChannel(map, first, 0);
    map = first;
  }
  for (int r = 0; r < map.rows; ++r) {
    float* row = map.ptr<float>(r);
    for (int c = 0; c < map.cols; ++c) {
      if (!std::isfinite(row[c]) || std::abs(row[c]) >= invalid_at) row[c] = kNaNf;
    }
  }
  return map;
}

cv::Mat ReadMaskPng(const std::string& path, cv::Size size) {
  cv::Mat mask = ReadImageGray(path);
  if (!size.empty()) CheckSize(mask, size, path, "the ground truth");
  return mask;
}

StereoSample LoadStereoSample(const StereoSampleInfo& info) {
  StereoSample sample;
  sample.info = info;
  switch (info.gt_format) {
    case StereoGtFormat::kPfm: sample.gt = ReadPfmDisparity(info.gt_path, std::numeric_limits<float>::infinity()); break;
    case StereoGtFormat::kSceneFlowPfm: sample.gt = ReadPfmDisparity(info.gt_path, 512.0f); break;
    case StereoGtFormat::kPng16: {
      sample.gt = ReadKittiDisparity(info.gt_path);
      if (info.gt_scale != 256) sample.gt *= 256.0 / info.gt_scale;
      break;
    }
    case StereoGtFormat::kPng8: sample.gt = ReadMiddleburyPngDisparity(info.gt_path, info.gt_scale); break;
  }
  const cv::Size left_size = ReadImageSize(info.left_path);
  CheckSize(sample.gt, left_size, info.gt_path, "the left image " + info.left_path);
  const cv::Size right_size = ReadImageSize(info.right_path);
  if (right_size != left_size) {
    THROW_DATA_ERROR(info.right_path) << "size " << right_size.width << "x" << right_size.height
                                      << " differs from the left image " << info.left_path << " (" << left_size.width
                                      << "x" << left_size.height << ")";
  }

  if (!info.all_mask_path.empty()) {
    // v2: pixels outside all.png are not evaluated at all.
    const cv::Mat all = ReadMaskPng(info.all_mask_path, sample.gt.size());
    sample.gt.setTo(kNaNf, all != 255);
  }
  sample.valid = cv::Mat(sample.gt.size(), CV_8UC1);
  for (int r = 0; r < sample.gt.rows; ++r) {
    const float* g = sample.gt.ptr<float>(r);
    uint8_t* v = sample.valid.ptr<uint8_t>(r);
    for (int c = 0; c < sample.gt.cols; ++c) v[c] = std::isfinite(g[c]) ? 255 : 0;
  }
  if (!info.nonocc_mask_path.empty()) {
    const cv::Mat mask = ReadMaskPng(info.nonocc_mask_path, sample.gt.size());
    sample.nonocc = mask == 255;
  } else if (!info.gt_noc_path.empty()) {
    // KITTI: the non-occluded GT is a subset of the occluded one with the same values.
    cv::Mat noc = ReadKittiDisparity(info.gt_noc_path);
    CheckSize(noc, sample.gt.size(), info.gt_noc_path, "the disp_occ ground truth " + info.gt_path);
    sample.nonocc = cv::Mat(noc.size(), CV_8UC1);
    for (int r = 0; r < noc.rows; ++r) {
      const float* n = noc.ptr<float>(r);
      uint8_t* m = sample.nonocc.ptr<uint8_t>(r);
      for (int c = 0; c < noc.cols; ++c) m[c] = std::isfinite(n[c]) ? 255 : 0;
    }
  }
  if (!sample.nonocc.empty() && cv::countNonZero(sample.nonocc & sample.valid) == 0) {
    THROW_DATA_ERROR(info.nonocc_mask_path.empty() ? info.gt_noc_path : info.nonocc_mask_path)
        << "non-occlusion mask selects no pixel with ground truth";
  }
  return sample;
}

MiddleburyCalib ReadBenchmarkCalib(const std::string& path) {
  std::ifstream in = OpenInputFile(path, /*binary=*/false);
  return ReadBenchmarkCalib(in, path);
}

MiddleburyCalib ReadBenchmarkCalib(std::istream& in, const std::string& source) {
  const MiddleburyCalib calib = ReadMiddleburyCalib(in, source);
  for (auto [key, value] : {std::pair<const char*, int>{"width", calib.width}, {"height", calib.height},
                            {"ndisp", calib.ndisp}}) {
    if (value <= 0) THROW_DATA_ERROR(source) << "calib.txt has no '" << key << "' entry";
  }
  return calib;
}

MiddleburyV2Info ReadMiddleburyV2Info(const std::string& path) {
  std::ifstream in = OpenInputFile(path, /*binary=*/false);
  return ReadMiddleburyV2Info(in, path);
}

MiddleburyV2Info ReadMiddleburyV2Info(std::istream& in, const std::string& source) {
  MiddleburyV2Info info;
  std::string scale_line, ndisp_line;
  if (!std::getline(in, scale_line)) THROW_DATA_ERROR(source) << "empty info.txt (line 1 must be the GT scale)";
  if (!ParseDouble(scale_line, &info.scale) || !(info.scale > 0)) {
    THROW_DATA_ERROR(source) << "line 1: GT scale must be a positive number, got '" << Trim(scale_line) << "'";
  }
  if (!std::getline(in, ndisp_line)) THROW_DATA_ERROR(source) << "line 2 (ndisp) is missing";
  if (!ParseInt(ndisp_line, &info.ndisp) || info.ndisp <= 0) {
    THROW_DATA_ERROR(source) << "line 2: ndisp must be a positive integer, got '" << Trim(ndisp_line) << "'";
  }
  return info;
}

}  // namespace igev::io
