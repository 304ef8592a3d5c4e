// MVS sets in the DTU training and test layouts (layouts documented in datasets.h).
#include <algorithm>
#include <cmath>
#include <fstream>

#include <opencv2/imgproc.hpp>

#include "io/base/check.h"
#include "io/base/file_util.h"
#include "io/base/logging.h"
#include "io/base/progress.h"
#include "io/depth_io.h"
#include "io/image_io.h"
#include "io/point_cloud.h"
#include "synthetic/dataset_util.h"
#include "synthetic/datasets.h"
#include "synthetic/ground_truth.h"

namespace igev::synthetic {
namespace {

using internal::Format;

// Offsets of dtu_yao.py's centre crop of the half-size 1600x1200 maps to 640x512.
constexpr int kCropX = 80;
constexpr int kCropY = 44;

// Stores an image-aligned map so that dtu_yao.py's nearest half-size resize and centre crop recover it.
cv::Mat ToAuthorsRawLayout(const cv::Mat& map) {
  cv::Mat raw(2 * (map.rows + 2 * kCropY), 2 * (map.cols + 2 * kCropX), map.type(), cv::Scalar::all(0));
  cv::Mat up;
  cv::resize(map, up, cv::Size(), 2, 2, cv::INTER_NEAREST);  // exact 2x2 replication
  up.copyTo(raw(cv::Rect(2 * kCropX, 2 * kCropY, up.cols, up.rows)));
  return raw;
}

cv::Mat ValidMask(const cv::Mat& depth) {
  cv::Mat mask = depth > 0;  // 255 where valid
  return mask;
}

void WriteScanList(const std::string& output_dir, const std::string& file) {
  std::vector<std::string> scans = internal::DoneItems(output_dir, "scan");
  std::sort(scans.begin(), scans.end(), [](const std::string& a, const std::string& b) {
    return std::stoi(a.substr(4)) < std::stoi(b.substr(4));
  });
  WriteFileAtomically(JoinPath(output_dir, file), [&](std::ostream& out) {
    for (const auto& scan : scans) out << scan << "\n";
  }, false);
}

struct ScanContent {
  Scene scene;
  std::vector<PinholeCamera> cameras;
  bool row = false;  // a multi-baseline row (LinearRigOptions), not the ring
};

// View pairs of a row of cameras: the nearest views first (score 1 / steps, the right one first at
// equal distance), as a sequence is matched. The MVSNet score would rank the far views first (it
// favours 5-degree angles) and so never show a network the small baselines a row is made for.
std::vector<io::ViewPair> RowViewPairs(int num_views, int max_sources) {
  std::vector<io::ViewPair> pairs;
  for (int ref = 0; ref < num_views; ++ref) {
    io::ViewPair pair;
    pair.ref_id = ref;
    for (int step = 1; step < num_views && static_cast<int>(pair.sources.size()) < max_sources; ++step) {
      for (const int k : {ref + step, ref - step}) {
        if (k >= 0 && k < num_views && static_cast<int>(pair.sources.size()) < max_sources) {
          pair.sources.emplace_back(k, 1.0 / step);
        }
      }
    }
    pairs.push_back(pair);
  }
  return pairs;
}

ScanContent MakeScan(const MvsSetOptions& options, TextureBank& bank, const Rng& scan_rng) {
  ScanContent scan;
  Rng rig_rng = scan_rng.Fork(2);
  const double fov = rig_rng.Uniform(options.min_fov_deg, options.max_fov_deg);
  const Eigen::Matrix3d K = IntrinsicsFromFov(options.width, options.height, fov);
  // Distance at which the object cluster fills about 60-90% of the image height (unscaled units).
  const double half_vfov = std::atan(0.5 * options.height / K(1, 1));
  const double cluster = options.scene.cluster_radius + 0.5 * options.scene.max_object_size;
  const double distance = cluster / std::tan(half_vfov) * rig_rng.Uniform(1.1, 1.6);
  // Floor and walls reach beyond the cameras, so no camera stands behind a wall.
  TabletopSceneOptions scene_options = options.scene;
  scene_options.floor_size = std::max(scene_options.floor_size, static_cast<float>(2 * (distance + cluster)));
  Rng scene_rng = scan_rng.Fork(1);
  scan.scene = GenerateTabletopScene(scene_options, bank, scene_rng);
  // A stream of its own, so that sets without linear rigs are rendered as before.
  Rng kind_rng = scan_rng.Fork(3);
  if (options.linear_rig_probability > 0 && kind_rng.Bernoulli(options.linear_rig_probability)) {
    LinearRigOptions rig =
        kind_rng.Bernoulli(options.linear_jitter_probability) ? options.linear_jittered : options.linear;
    rig.num_views = options.num_views;
    rig.distance = distance * options.scene.scale;
    // The row's whole span stays within 60% of the image width at the target, so that the target
    // stays in view of the outer cameras.
    const double widest = 0.6 * options.width / std::max(1, options.num_views - 1);
    const double hi = std::max(options.min_step_disparity, std::min(options.max_step_disparity, widest));
    rig.step_disparity = kind_rng.LogUniform(options.min_step_disparity, hi);
    scan.cameras = MakeLinearRig(rig, scan.scene.focus.cast<double>(), options.width, options.height, K, kind_rng);
    scan.row = true;
    return scan;
  }
  RingRigOptions rig = options.rig;
  rig.num_views = options.num_views;
  rig.radius = distance * options.scene.scale;
  scan.cameras = MakeRingRig(rig, scan.scene.focus.cast<double>(), options.width, options.height, K, rig_rng);
  return scan;
}

void GenerateTrainScan(const MvsSetOptions& options, const std::string& scan_name, const ScanContent& scan,
                       const Rng& scan_rng) {
  const std::string& out = options.output_dir;
  const std::string image_dir = JoinPath(out, "Rectified/" + scan_name + "_train");
  const std::string cam_dir = JoinPath(out, options.cameras_folder + "/" + scan_name + "_train");
  const std::string depth_dir = JoinPath(out, options.depth_folder + "/" + scan_name);
  for (const auto& dir : {image_dir, cam_dir, depth_dir}) CreateDirs(dir);
  const Renderer renderer(scan.scene, options.render.num_threads);
  std::vector<Lighting> lightings;
  for (int l = 0; l < options.num_lights; ++l) {
    Rng light_rng = scan_rng.Fork(100 + l);
    lightings.push_back(RandomLighting(scan.scene, false, light_rng));
  }
  std::vector<cv::Mat> depths;
  for (int v = 0; v < options.num_views; ++v) {
    const GeometryBuffer g = renderer.Trace(scan.cameras[v], options.render);
    for (int l = 0; l < options.num_lights; ++l) {
      Rng effects_rng = scan_rng.Fork(1000 + 64 * v + l);
      const CameraEffects effects = CameraEffects::Draw(options.effects, effects_rng);
      const cv::Mat radiance = renderer.Shade(g, lightings[l], options.render);
      const cv::Mat image = ApplyCameraEffects(radiance, lightings[l].NominalExposure(), effects, effects_rng);
      io::WriteImageRgb(JoinPath(image_dir, Format("rect_%03d_%d_r5000.png", v + 1, l)), image);
    }
    const cv::Mat mask = ValidMask(g.depth);
    const bool raw = options.authors_depth_layout;
    io::WritePfm(JoinPath(depth_dir, Format("depth_map_%04d.pfm", v)), raw ? ToAuthorsRawLayout(g.depth) : g.depth);
    io::WriteImageRaw(JoinPath(depth_dir, Format("depth_visual_%04d.png", v)), raw ? ToAuthorsRawLayout(mask) : mask);
    const auto [dmin, dmax] = DepthRange(g.depth, options.depth_margin);
    io::WriteMvsnetCamera(JoinPath(cam_dir, Format("%08d_cam.txt", v)),
                          internal::ToMvsnetCamera(scan.cameras[v], options.intrinsics_scale, dmin, dmax));
    depths.push_back(g.depth);
  }
  const auto pairs = scan.row ? RowViewPairs(options.num_views, options.max_sources)
                              : ComputeViewPairs(scan.cameras, depths, options.max_sources);
  io::WritePairFile(JoinPath(cam_dir, "pair.txt"), pairs);
  const std::string shared_pairs = JoinPath(out, options.cameras_folder + "/pair.txt");
  if (!FileExists(shared_pairs)) io::WritePairFile(shared_pairs, pairs);
}

}  // namespace

namespace {

void GenerateTestScan(const MvsSetOptions& options, const std::string& scan_name, const ScanContent& scan,
                      const Rng& scan_rng) {
  const std::string scan_dir = JoinPath(options.output_dir, scan_name);
  for (const auto& sub : {"images", "cams", "depth_gt"}) CreateDirs(JoinPath(scan_dir, sub));
  const Renderer renderer(scan.scene, options.render.num_threads);
  Rng light_rng = scan_rng.Fork(100);
  const Lighting lighting = RandomLighting(scan.scene, false, light_rng);
  std::vector<cv::Mat> depths;
  io::PointCloud cloud;
  const double voxel = scan.scene.radius / 250;
  for (int v = 0; v < options.num_views; ++v) {
    const GeometryBuffer g = renderer.Trace(scan.cameras[v], options.render);
    Rng effects_rng = scan_rng.Fork(1000 + 64 * v);
    const CameraEffects effects = CameraEffects::Draw(options.effects, effects_rng);
    const cv::Mat radiance = renderer.Shade(g, lighting, options.render);
    const cv::Mat image = ApplyCameraEffects(radiance, lighting.NominalExposure(), effects, effects_rng);
    io::WriteImageRgb(JoinPath(scan_dir, Format("images/%08d.jpg", v)), image);
    io::WritePfm(JoinPath(scan_dir, Format("depth_gt/%08d.pfm", v)), g.depth);
    const auto [dmin, dmax] = DepthRange(g.depth, options.depth_margin);
    io::WriteMvsnetCamera(JoinPath(scan_dir, Format("cams/%08d_cam.txt", v)),
                          internal::ToMvsnetCamera(scan.cameras[v], 1.0, dmin, dmax));
    const io::PointCloud view_cloud = BackprojectDepth(scan.cameras[v], g.depth, image, 2);
    cloud.points.insert(cloud.points.end(), view_cloud.points.begin(), view_cloud.points.end());
    cloud.colors.insert(cloud.colors.end(), view_cloud.colors.begin(), view_cloud.colors.end());
    cloud = VoxelDownsample(cloud, voxel);
    depths.push_back(g.depth);
  }
  io::WritePairFile(JoinPath(scan_dir, "pair.txt"), scan.row ? RowViewPairs(options.num_views, options.max_sources)
                                                               : ComputeViewPairs(scan.cameras, depths, options.max_sources));
  io::WritePointCloudPly(JoinPath(scan_dir, "gt_points.ply"), cloud);
  io::WriteTriangleMeshPly(JoinPath(scan_dir, "gt_mesh.ply"), SceneToMesh(scan.scene));
}

}  // namespace

MvsSetOptions::MvsSetOptions() {
  scene.scale = 500;
  rig.num_rings = 2;
  rig.min_elevation_deg = 20;
  rig.max_elevation_deg = 50;
  rig.azimuth_span_deg = 160;  // DTU-like: a partial hemisphere in front of the objects
  rig.position_jitter = 0.03;
  rig.target_jitter = 0.03;
  rig.roll_jitter_deg = 2;
  render.supersample = 2;
  linear_jittered.position_jitter = 0.1;
  linear_jittered.rotation_jitter_deg = 0.5;
}

bool MvsSetOptions::Check() const {
  return !output_dir.empty() && num_scenes >= 1 && first_scene >= 0 && num_views >= 5 && width >= 32 &&
         height >= 32 && num_lights >= 1 && num_lights <= 64 && intrinsics_scale > 0 && !cameras_folder.empty() &&
         !depth_folder.empty() && depth_margin >= 0 && depth_margin < 0.5 && max_sources >= 1 &&
         linear_rig_probability >= 0 && linear_rig_probability <= 1 && min_step_disparity > 0 &&
         min_step_disparity <= max_step_disparity && linear_jitter_probability >= 0 &&
         linear_jitter_probability <= 1 && min_fov_deg > 5 && min_fov_deg <= max_fov_deg && max_fov_deg < 150 && scene.Check() &&
         textures.Check() && effects.Check() && render.Check();
}

void GenerateMvsSet(const MvsSetOptions& options) {
  THROW_CHECK(options.Check()) << "invalid MvsSetOptions";
  const bool train = options.layout == MvsLayout::kTrain;
  LogHeading(std::string("Synthetic MVS set (") + (train ? "DTU training" : "DTU test") + " layout) in " +
             options.output_dir);
  LOG_INFO << options.num_scenes << " scans x " << options.num_views << " views, " << options.width << "x"
           << options.height << (train ? ", " + std::to_string(options.num_lights) + " lights" : "") << ", seed "
           << options.seed;
  CreateDirs(options.output_dir);
  TextureBank bank(options.textures);
  const Rng root(options.seed);
  ProgressReporter progress("scan", options.num_scenes);
  for (int i = options.first_scene; i < options.first_scene + options.num_scenes; ++i) {
    const std::string scan_name = "scan" + std::to_string(i + 1);
    if (!options.overwrite && internal::IsDone(options.output_dir, scan_name)) {
      progress.Skip(scan_name, "already generated");
      continue;
    }
    const Rng scan_rng = root.Fork(static_cast<uint64_t>(i));
    const ScanContent scan = MakeScan(options, bank, scan_rng);
    if (train) {
      GenerateTrainScan(options, scan_name, scan, scan_rng);
    } else {
      GenerateTestScan(options, scan_name, scan, scan_rng);
    }
    internal::MarkDone(options.output_dir, scan_name);
    progress.Step(scan_name);
  }
  WriteScanList(options.output_dir, "scans.txt");
}

bool MultiBaselineSetOptions::Check() const {
  return !output_dir.empty() && num_scenes >= 1 && first_scene >= 0 && num_views >= 2 && width >= 32 &&
         height >= 32 && min_max_disparity > 0 && min_max_disparity <= max_max_disparity && mvs.scene.Check() &&
         mvs.textures.Check() && mvs.effects.Check() && mvs.render.Check();
}

void GenerateMultiBaselineSet(const MultiBaselineSetOptions& options) {
  THROW_CHECK(options.Check()) << "invalid MultiBaselineSetOptions";
  LogHeading("Synthetic multi-baseline sets in " + options.output_dir);
  LOG_INFO << options.num_scenes << " scenes x " << options.num_views << " views, " << options.width << "x"
           << options.height << ", largest disparity " << options.min_max_disparity << "-" << options.max_max_disparity
           << " px a step, seed " << options.seed;
  CreateDirs(options.output_dir);
  MvsSetOptions mvs = options.mvs;
  mvs.output_dir = options.output_dir;
  mvs.width = options.width;
  mvs.height = options.height;
  mvs.num_views = options.num_views;
  mvs.linear_rig_probability = 1;
  mvs.linear_jitter_probability = 0;
  TextureBank bank(mvs.textures);
  const Rng root(options.seed);
  const int ref = options.num_views / 2;
  ProgressReporter progress("scene", options.num_scenes);
  for (int i = options.first_scene; i < options.first_scene + options.num_scenes; ++i) {
    const std::string name = Format("scene_%03d", i);
    if (!options.overwrite && internal::IsDone(options.output_dir, name)) {
      progress.Skip(name, "already generated");
      continue;
    }
    const Rng scan_rng = root.Fork(static_cast<uint64_t>(i));
    const ScanContent scan = MakeScan(mvs, bank, scan_rng);
    const Renderer renderer(scan.scene, mvs.render.num_threads);
    // The step follows from the reference's depths: its nearest surfaces move max_disparity a step.
    const PinholeCamera& middle = scan.cameras[ref];
    const GeometryBuffer g_ref = renderer.Trace(middle, mvs.render);
    std::vector<float> depths;
    for (int y = 0; y < g_ref.depth.rows; ++y) {
      for (int x = 0; x < g_ref.depth.cols; ++x) {
        if (g_ref.depth.at<float>(y, x) > 0) depths.push_back(g_ref.depth.at<float>(y, x));
      }
    }
    THROW_CHECK(!depths.empty()) << name << ": the reference view sees nothing";
    std::nth_element(depths.begin(), depths.begin() + depths.size() / 100, depths.end());
    const double near = depths[depths.size() / 100];
    Rng step_rng = scan_rng.Fork(4);
    const double max_disparity = step_rng.Uniform(options.min_max_disparity, options.max_max_disparity);
    const double focal = middle.K(0, 0);
    const double step = max_disparity * near / focal;
    Rng light_rng = scan_rng.Fork(100);
    const Lighting lighting = RandomLighting(scan.scene, false, light_rng);
    const std::string dir = JoinPath(options.output_dir, name);
    CreateDirs(dir);
    for (int k = 0; k < options.num_views; ++k) {
      const PinholeCamera camera = middle.Shifted(Eigen::Vector3d((k - ref) * step, 0, 0));
      const GeometryBuffer g = k == ref ? g_ref : renderer.Trace(camera, mvs.render);
      Rng effects_rng = scan_rng.Fork(1000 + 64 * k);
      const CameraEffects effects = CameraEffects::Draw(mvs.effects, effects_rng);
      const cv::Mat radiance = renderer.Shade(g, lighting, mvs.render);
      const cv::Mat image = ApplyCameraEffects(radiance, lighting.NominalExposure(), effects, effects_rng);
      io::WriteImageRgb(JoinPath(dir, Format("im%d.png", k)), image);
    }
    cv::Mat disparity = DisparityFromDepth(g_ref.depth, focal, step);
    disparity.setTo(0, ~(g_ref.depth > 0));
    io::WritePfm(JoinPath(dir, Format("disp%d.pfm", ref)), disparity);
    internal::MarkDone(options.output_dir, name);
    progress.Step(name + Format(": step for %d px", static_cast<int>(std::lround(max_disparity))));
  }
}

}  // namespace igev::synthetic
