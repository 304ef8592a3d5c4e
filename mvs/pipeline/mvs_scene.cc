#include "mvs/pipeline/mvs_scene.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <set>

#include "io/base/check.h"
#include "io/base/file_util.h"
#include "io/base/logging.h"
#include "io/colmap_model.h"
#include "io/image_io.h"
#include "io/mvsnet_io.h"

namespace igev::mvs {
namespace fs = std::filesystem;

bool SceneOptions::Check() const {
  const bool override_ok = (depth_min_override <= 0 && depth_max_override <= 0) ||
                           (depth_min_override > 0 && depth_max_override > depth_min_override);
  return view_selection.Check() && depth_range.Check() && override_ok;
}

std::vector<io::ViewPair> MvsScene::Pairs() const {
  std::vector<io::ViewPair> pairs;
  for (const MvsProblem& p : problems) {
    io::ViewPair pair;
    pair.ref_id = p.ref;
    for (size_t k = 0; k < p.sources.size(); ++k) pair.sources.emplace_back(p.sources[k], p.scores[k]);
    pairs.push_back(pair);
  }
  return pairs;
}

namespace {

void Warn(MvsScene& scene, const std::string& message) {
  LOG_WARNING << message;
  scene.warnings.push_back(message);
}

}  // namespace

MvsScene LoadColmapScene(const std::string& workspace, const SceneOptions& options) {
  THROW_CHECK(options.Check()) << "invalid scene options";
  const std::string model_dir = io::FindSparseModelDir(workspace);
  const io::SparseModel model = io::ReadSparseModel(model_dir);
  model.Validate(model_dir);
  if (model.images.empty()) THROW_DATA_ERROR(model_dir) << "the sparse model has no registered images";
  if (model.points3D.empty()) {
    THROW_DATA_ERROR(model_dir) << "the sparse model has no 3-D points: view selection and depth ranges need them "
                                   "(pass --depth-min/--depth-max and a pair.txt, or rerun the mapper)";
  }
  const std::string image_root = JoinPath(workspace, "images");

  // Image-name order gives stable view indices across runs.
  std::vector<const io::Image*> images;
  for (const auto& [id, image] : model.images) images.push_back(&image);
  std::sort(images.begin(), images.end(), [](const io::Image* a, const io::Image* b) { return a->name < b->name; });

  MvsScene scene;
  std::vector<io::image_t> ids;
  for (const io::Image* image : images) {
    const io::Camera& camera = model.cameras.at(image->camera_id);
    if (!camera.IsPinhole()) {
      THROW_DATA_ERROR(model_dir) << "camera " << camera.camera_id << " of image " << image->name << " is "
                                  << io::CameraModelName(camera.model_id)
                                  << ", a distorted model: undistort first (colmap image_undistorter, or "
                                     "`igev_mvs run` which does it)";
    }
    MvsView view;
    view.index = static_cast<int>(scene.views.size());
    view.name = image->name;
    view.image_path = JoinPath(image_root, image->name);
    if (!FileExists(view.image_path)) {
      THROW_DATA_ERROR(view.image_path) << "image of the sparse model (image id " << image->image_id
                                        << ") is missing on disk";
    }
    const cv::Size size = io::ReadImageSize(view.image_path);
    if (static_cast<uint64_t>(size.width) != camera.width || static_cast<uint64_t>(size.height) != camera.height) {
      THROW_DATA_ERROR(view.image_path) << "image is " << size.width << "x" << size.height << " but its camera "
                                        << camera.camera_id << " is " << camera.width << "x" << camera.height;
    }
    view.width = size.width;
    view.height = size.height;
    // COLMAP puts the centre of the top-left pixel at (0.5, 0.5); the networks and the fusion use
    // integer pixel centres (as the authors' code), so shift the principal point by half a pixel.
    view.K = camera.K();
    view.K(0, 2) -= 0.5;
    view.K(1, 2) -= 0.5;
    view.world_to_cam = image->WorldToCamera();
    scene.views.push_back(view);
    ids.push_back(image->image_id);
  }

  const std::vector<io::ViewPair> pairs = SelectSourceViews(model, ids, options.view_selection);
  for (size_t i = 0; i < scene.views.size(); ++i) {
    if (pairs[i].sources.empty()) {
      Warn(scene, "view " + scene.views[i].name + " has no source views (no shared sparse points): skipped");
      continue;
    }
    MvsProblem problem;
    problem.ref = static_cast<int>(i);
    for (const auto& [j, s] : pairs[i].sources) {
      problem.sources.push_back(j);
      problem.scores.push_back(s);
    }
    if (options.depth_min_override > 0) {
      problem.depth_min = options.depth_min_override;
      problem.depth_max = options.depth_max_override;
    } else {
      const auto range = ComputeDepthRange(model, ids[i], options.depth_range);
      if (!range) {
        Warn(scene, "view " + scene.views[i].name + " observes too few sparse points for a depth range: skipped "
                    "(pass --depth-min/--depth-max to force one)");
        continue;
      }
      problem.depth_min = range->first;
      problem.depth_max = range->second;
    }
    scene.problems.push_back(problem);
  }
  return scene;
}

MvsScene MultiBaselineScene(const io::MultiBaselineSet& set, double focal, double depth_min, double depth_max) {
  THROW_CHECK(focal > 0 && depth_min > 0 && depth_max > depth_min)
      << "MultiBaselineScene: need focal > 0 and 0 < depth_min < depth_max";
  MvsScene scene;
  const int n = static_cast<int>(set.view_paths.size());
  Eigen::Matrix3d K = Eigen::Matrix3d::Identity();
  K(0, 0) = K(1, 1) = focal;
  K(0, 2) = 0.5 * (set.image_size.width - 1);
  K(1, 2) = 0.5 * (set.image_size.height - 1);
  for (int k = 0; k < n; ++k) {
    MvsView view;
    view.index = k;
    view.name = std::filesystem::path(set.view_paths[k]).filename().string();
    view.image_path = set.view_paths[k];
    view.width = set.image_size.width;
    view.height = set.image_size.height;
    view.K = K;
    view.world_to_cam(0, 3) = -k;  // camera centre at x = k
    scene.views.push_back(view);
  }
  MvsProblem problem;
  problem.ref = set.reference;
  for (int step = 1; step < n; ++step) {
    for (const int k : {set.reference + step, set.reference - step}) {
      if (k < 0 || k >= n) continue;
      problem.sources.push_back(k);
      problem.scores.push_back(1.0 / step);
    }
  }
  problem.depth_min = depth_min;
  problem.depth_max = depth_max;
  scene.problems.push_back(problem);
  return scene;
}

MvsScene LoadDtuScene(const std::string& scan_dir, const SceneOptions& options) {
  THROW_CHECK(options.Check()) << "invalid scene options";
  // Views are the ids of pair.txt; each one's cam file and image must exist.
  const io::MvsnetScan scan = io::ReadMvsnetScan(scan_dir, /*require_images=*/true);
  const std::string& pair_path = scan.pair_path;
  const std::vector<io::ViewPair>& pairs = scan.pairs;
  MvsScene scene;
  int max_id = -1;
  for (const io::MvsnetScanView& v : scan.views) max_id = std::max(max_id, v.id);
  std::vector<io::MvsnetCamera> cams(max_id + 1);
  scene.views.resize(max_id + 1);
  for (int id = 0; id <= max_id; ++id) {
    scene.views[id].index = id;
    char name[16];
    std::snprintf(name, sizeof(name), "%08d", id);
    scene.views[id].name = name;
  }
  for (const io::MvsnetScanView& v : scan.views) {
    MvsView& view = scene.views[v.id];
    cams[v.id] = v.camera;
    view.image_path = v.image_path;
    const cv::Size size = io::ReadImageSize(view.image_path);
    view.width = size.width;
    view.height = size.height;
    view.K = v.camera.intrinsic;
    view.world_to_cam = v.camera.extrinsic;
  }
  for (const io::ViewPair& p : pairs) {
    if (p.sources.empty()) {
      Warn(scene, "view " + scene.views[p.ref_id].name + " has no source views in " + pair_path + ": skipped");
      continue;
    }
    MvsProblem problem;
    problem.ref = p.ref_id;
    for (const auto& [j, s] : p.sources) {
      problem.sources.push_back(j);
      problem.scores.push_back(s);
    }
    if (options.depth_min_override > 0) {
      problem.depth_min = options.depth_min_override;
      problem.depth_max = options.depth_max_override;
    } else {
      problem.depth_min = cams[p.ref_id].depth_min();
      problem.depth_max = cams[p.ref_id].depth_max();
      if (!(problem.depth_min > 0 && problem.depth_max > problem.depth_min)) {
        THROW_DATA_ERROR(io::FindMvsnetCameraPath(scan_dir, p.ref_id))
            << "depth range [" << problem.depth_min << ", " << problem.depth_max
            << "] is not valid (the last line must be 'depth_min ... depth_max', e.g. IterMVS's processed cams)";
      }
    }
    scene.problems.push_back(problem);
  }
  return scene;
}

WorkingSize ComputeWorkingSize(int width, int height, int max_image_size, int fixed_width, int fixed_height,
                               double scale) {
  THROW_CHECK(width > 0 && height > 0) << "image size " << width << "x" << height;
  const auto round32 = [](double v) { return std::max(32, static_cast<int>(std::lround(v / 32.0)) * 32); };
  WorkingSize size;
  if (fixed_width > 0 && fixed_height > 0) {
    size.width = round32(fixed_width);
    size.height = round32(fixed_height);
    return size;
  }
  THROW_CHECK(max_image_size >= 32) << "max image size " << max_image_size;
  THROW_CHECK(scale > 0) << "working-size scale must be > 0, got " << scale;
  const double factor = std::min(1.0, static_cast<double>(max_image_size) / std::max(width, height)) * scale;
  size.width = std::max(32, static_cast<int>(std::floor(width * factor / 32.0 + 1e-9)) * 32);
  size.height = std::max(32, static_cast<int>(std::floor(height * factor / 32.0 + 1e-9)) * 32);
  return size;
}

Eigen::Matrix3d ScaleIntrinsics(const Eigen::Matrix3d& K, int width, int height, int new_width, int new_height) {
  Eigen::Matrix3d out = K;
  out.row(0) *= static_cast<double>(new_width) / width;
  out.row(1) *= static_cast<double>(new_height) / height;
  return out;
}

}  // namespace igev::mvs
