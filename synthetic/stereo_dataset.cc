// Stereo sets in the Scene Flow layout (documented in datasets.h).
#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

#include <Eigen/Geometry>

#include "io/base/check.h"
#include "io/base/file_util.h"
#include "io/base/logging.h"
#include "io/base/progress.h"
#include "io/depth_io.h"
#include "io/image_io.h"
#include "synthetic/dataset_util.h"
#include "synthetic/datasets.h"
#include "synthetic/ground_truth.h"

namespace igev::synthetic {
namespace {

using internal::Format;

// Base camera of the flying scenes: at the origin looking along +y with z up, moved and turned a little
// per frame.
PinholeCamera FrameCamera(const StereoSetOptions& options, const Eigen::Matrix3d& K, const FlyingSceneOptions& scene,
                          Rng& rng) {
  const double s = scene.scale;
  const Eigen::Vector3d eye(rng.Normal(0, 0.1 * scene.min_depth * s), rng.Normal(0, 0.1 * scene.min_depth * s),
                            rng.Normal(0, 0.1 * scene.min_depth * s));
  const double yaw = rng.Uniform(-8, 8) * M_PI / 180, pitch = rng.Uniform(-6, 6) * M_PI / 180;
  const double roll = rng.Uniform(-3, 3) * M_PI / 180;
  const Eigen::Vector3d forward(std::sin(yaw) * std::cos(pitch), std::cos(yaw) * std::cos(pitch), std::sin(pitch));
  PinholeCamera camera;
  camera.width = options.width;
  camera.height = options.height;
  camera.K = K;
  Eigen::Matrix4d roll4 = Eigen::Matrix4d::Identity();
  roll4.topLeftCorner<3, 3>() = Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  camera.cam_from_world = roll4 * LookAt(eye, eye + forward, Eigen::Vector3d::UnitZ());
  return camera;
}

float MinPositive(const cv::Mat& depth) {
  float lo = std::numeric_limits<float>::infinity();
  for (int i = 0; i < depth.rows * depth.cols; ++i) {
    const float z = depth.ptr<float>()[i];
    if (z > 0) lo = std::min(lo, z);
  }
  return lo;
}

}  // namespace

bool StereoSetOptions::Check() const {
  return !output_dir.empty() && !split.empty() && num_scenes >= 1 && first_scene >= 0 && first_scene <= 9999 &&
         first_scene + num_scenes <= 10000 && frames_per_scene >= 1 && frames_per_scene <= 9999 && width >= 32 &&
         height >= 32 && min_max_disparity > 0 && min_max_disparity <= max_max_disparity && min_fov_deg > 5 &&
         min_fov_deg <= max_fov_deg && max_fov_deg < 150 && (write_cleanpass || write_finalpass) && scene.Check() &&
         textures.Check() && effects.Check() && render.Check();
}

void GenerateStereoSet(const StereoSetOptions& options) {
  THROW_CHECK(options.Check()) << "invalid StereoSetOptions";
  LogHeading("Synthetic stereo set (Scene Flow layout) in " + options.output_dir);
  LOG_INFO << options.num_scenes << " scenes x " << options.frames_per_scene << " frames, " << options.width << "x"
           << options.height << ", max disparity " << options.min_max_disparity << "-" << options.max_max_disparity
           << " px, seed " << options.seed;
  TextureBank bank(options.textures);
  const Rng root(options.seed);
  ProgressReporter progress("scene", options.num_scenes);
  for (int i = options.first_scene; i < options.first_scene + options.num_scenes; ++i) {
    const std::string scene_path = options.split + "/A/" + Format("%04d", i);
    const std::string marker = "stereo_" + options.split + "_" + Format("%04d", i);
    if (!options.overwrite && internal::IsDone(options.output_dir, marker)) {
      progress.Skip(scene_path, "already generated");
      continue;
    }
    const Rng scene_rng = root.Fork(static_cast<uint64_t>(i));
    Rng content_rng = scene_rng.Fork(1);
    Rng camera_rng = scene_rng.Fork(2);
    const double fov = camera_rng.Uniform(options.min_fov_deg, options.max_fov_deg);
    FlyingSceneOptions scene_options = options.scene;
    scene_options.fov_degrees = static_cast<float>(fov);
    scene_options.aspect = static_cast<float>(options.width) / options.height;
    const Scene scene = GenerateFlyingScene(scene_options, bank, content_rng);
    Rng light_rng = scene_rng.Fork(3);
    const Lighting lighting = RandomLighting(scene, true, light_rng);
    const Renderer renderer(scene, options.render.num_threads);
    const Eigen::Matrix3d K = IntrinsicsFromFov(options.width, options.height, fov);
    const double focal = K(0, 0);
    std::vector<std::string> passes;
    if (options.write_cleanpass) passes.push_back("frames_cleanpass");
    if (options.write_finalpass) passes.push_back("frames_finalpass");
    for (const auto& side : {"left", "right"}) {
      for (const auto& pass : passes) CreateDirs(JoinPath(options.output_dir, pass + "/" + scene_path + "/" + side));
      CreateDirs(JoinPath(options.output_dir, "disparity/" + scene_path + "/" + side));
    }
    std::ostringstream camera_data;
    camera_data.precision(10);
    for (int f = 0; f < options.frames_per_scene; ++f) {
      Rng frame_rng = scene_rng.Fork(100 + f);
      const PinholeCamera left = FrameCamera(options, K, scene_options, frame_rng);
      const GeometryBuffer left_g = renderer.Trace(left, options.render);
      // Baseline so that the nearest surface has the frame's largest disparity.
      const double target = frame_rng.Uniform(options.min_max_disparity, options.max_max_disparity);
      const float z_min = MinPositive(left_g.depth);
      THROW_CHECK(std::isfinite(z_min)) << "stereo frame without any surface";
      const double baseline = target * z_min / focal;
      const PinholeCamera right = left.Shifted(Eigen::Vector3d(baseline, 0, 0));
      const GeometryBuffer right_g = renderer.Trace(right, options.render);
      const cv::Mat left_radiance = renderer.Shade(left_g, lighting, options.render);
      const cv::Mat right_radiance = renderer.Shade(right_g, lighting, options.render);
      const std::string name = Format("%04d", f);
      const float exposure = lighting.NominalExposure();
      if (options.write_cleanpass) {
        Rng unused(0);
        const CameraEffects clean;
        io::WriteImageRgb(JoinPath(options.output_dir, "frames_cleanpass/" + scene_path + "/left/" + name + ".png"),
                          ApplyCameraEffects(left_radiance, exposure, clean, unused));
        io::WriteImageRgb(JoinPath(options.output_dir, "frames_cleanpass/" + scene_path + "/right/" + name + ".png"),
                          ApplyCameraEffects(right_radiance, exposure, clean, unused));
      }
      if (options.write_finalpass) {
        // One camera setting for the pair (a synchronised rig), independent sensor noise per image.
        Rng effects_rng = frame_rng.Fork(1);
        const CameraEffects effects = CameraEffects::Draw(options.effects, effects_rng);
        Rng left_noise = frame_rng.Fork(2), right_noise = frame_rng.Fork(3);
        io::WriteImageRgb(JoinPath(options.output_dir, "frames_finalpass/" + scene_path + "/left/" + name + ".png"),
                          ApplyCameraEffects(left_radiance, exposure, effects, left_noise));
        io::WriteImageRgb(JoinPath(options.output_dir, "frames_finalpass/" + scene_path + "/right/" + name + ".png"),
                          ApplyCameraEffects(right_radiance, exposure, effects, right_noise));
      }
      io::WritePfm(JoinPath(options.output_dir, "disparity/" + scene_path + "/left/" + name + ".pfm"),
                   DisparityFromDepth(left_g.depth, focal, baseline));
      if (options.write_right_disparity) {
        io::WritePfm(JoinPath(options.output_dir, "disparity/" + scene_path + "/right/" + name + ".pfm"),
                     DisparityFromDepth(right_g.depth, focal, baseline));
      }
      camera_data << f << " " << K(0, 0) << " " << K(1, 1) << " " << K(0, 2) << " " << K(1, 2) << " " << baseline
                  << "\n";
    }
    const std::string camera_dir = JoinPath(options.output_dir, "camera_data/" + scene_path);
    CreateDirs(camera_dir);
    WriteFileAtomically(JoinPath(camera_dir, "camera_data.txt"), [&](std::ostream& out) {
      out << "# frame fx fy cx cy baseline (pixel centres at integer coordinates; disparity = fx * baseline / z)\n"
          << camera_data.str();
    }, false);
    internal::MarkDone(options.output_dir, marker);
    progress.Step(scene_path);
  }
}

}  // namespace igev::synthetic
