// The demo scene of the whole-pipeline run (layout documented in datasets.h).
#include <algorithm>
#include <cmath>

#include <Eigen/Geometry>

#include "io/base/check.h"
#include "io/base/file_util.h"
#include "io/base/logging.h"
#include "io/base/progress.h"
#include "io/colmap_model.h"
#include "io/depth_io.h"
#include "io/image_io.h"
#include "io/point_cloud.h"
#include "synthetic/dataset_util.h"
#include "synthetic/datasets.h"
#include "synthetic/ground_truth.h"

namespace igev::synthetic {
namespace {

using internal::Format;

constexpr char kReadme[] = R"(Synthetic demo scene rendered by igev_synth (synthetic), with exact ground truth.

images/%08d.jpg        input images: a COLMAP image folder and the DTU test layout at once
cams/%08d_cam.txt      true cameras, MVSNet format: world-to-camera extrinsic, K of the image with pixel
                       centres at integer coordinates, depth line "depth_min depth_max" (GT range +-5%)
pair.txt               view pairs from the ground truth (MVSNet score)
depth_gt/%08d.pfm      exact z-depth per pixel (0 = background), image-aligned
sparse_gt/             COLMAP text model with the true poses: PINHOLE with cx, cy + 0.5 (COLMAP's pixel
                       convention), points3D = ground-truth surface samples with their true tracks
gt_points.ply          coloured ground-truth point cloud (all views' depths, voxel-downsampled)
gt_mesh.ply            the scene's triangles (the surface the depths were cast against)
Units are arbitrary scene units (the object cluster has a radius of about 1.3).
)";

// Ground-truth 3-D points with their true tracks, as a COLMAP sparse model.
io::SparseModel MakeSparseModel(const std::vector<PinholeCamera>& cameras, const std::vector<cv::Mat>& depths,
                                const std::vector<cv::Mat>& images, double voxel) {
  io::SparseModel model;
  io::Camera camera;
  camera.camera_id = 1;
  camera.model_id = static_cast<int>(io::CameraModelId::kPinhole);
  camera.width = static_cast<uint64_t>(cameras[0].width);
  camera.height = static_cast<uint64_t>(cameras[0].height);
  camera.params = cameras[0].ToColmapParams();
  model.cameras[1] = camera;
  for (size_t v = 0; v < cameras.size(); ++v) {
    io::Image image;
    image.image_id = static_cast<io::image_t>(v + 1);
    const Eigen::Quaterniond q(cameras[v].R());
    image.qvec = Eigen::Vector4d(q.w(), q.x(), q.y(), q.z());
    image.tvec = cameras[v].t();
    image.camera_id = 1;
    image.name = Format("%08d.jpg", static_cast<int>(v));
    model.images[image.image_id] = image;
  }
  io::PointCloud samples;
  for (size_t v = 0; v < cameras.size(); ++v) {
    const io::PointCloud view = BackprojectDepth(cameras[v], depths[v], images[v], 16);
    samples.points.insert(samples.points.end(), view.points.begin(), view.points.end());
    samples.colors.insert(samples.colors.end(), view.colors.begin(), view.colors.end());
  }
  samples = VoxelDownsample(samples, voxel);
  io::point3D_t next_id = 1;
  for (size_t i = 0; i < samples.size(); ++i) {
    const Eigen::Vector3d x = samples.points[i].cast<double>();
    std::vector<std::pair<size_t, Eigen::Vector2d>> observations;
    for (size_t v = 0; v < cameras.size(); ++v) {
      const Eigen::Vector3d p = cameras[v].Project(x);
      const int u = static_cast<int>(std::lround(p.x())), r = static_cast<int>(std::lround(p.y()));
      if (p.z() <= 0 || u < 0 || r < 0 || u >= depths[v].cols || r >= depths[v].rows) continue;
      const float z = depths[v].at<float>(r, u);
      if (z <= 0 || std::abs(z - p.z()) > 0.005 * p.z()) continue;
      observations.emplace_back(v, Eigen::Vector2d(p.x() + 0.5, p.y() + 0.5));  // COLMAP pixel convention
    }
    if (observations.size() < 2) continue;
    io::Point3D point;
    point.point3D_id = next_id++;
    point.xyz = x;
    point.rgb << samples.colors[i][0], samples.colors[i][1], samples.colors[i][2];
    for (const auto& [v, xy] : observations) {
      io::Image& image = model.images[static_cast<io::image_t>(v + 1)];
      io::Point2D p2d;
      p2d.xy = xy;
      p2d.point3D_id = point.point3D_id;
      point.track.push_back({image.image_id, static_cast<uint32_t>(image.points2D.size())});
      image.points2D.push_back(p2d);
    }
    model.points3D[point.point3D_id] = point;
  }
  return model;
}

}  // namespace

bool DemoSceneOptions::Check() const {
  return !output_dir.empty() && num_views >= 3 && width >= 64 && height >= 64 && supersample >= 1 &&
         supersample <= 4;
}

void GenerateDemoScene(const DemoSceneOptions& options) {
  THROW_CHECK(options.Check()) << "invalid DemoSceneOptions";
  LogHeading("Synthetic demo scene in " + options.output_dir);
  Timer timer;
  const std::string& out = options.output_dir;
  for (const auto& sub : {"images", "cams", "depth_gt", "sparse_gt"}) CreateDirs(JoinPath(out, sub));
  TextureBankOptions texture_options;
  texture_options.texture_dir = options.texture_dir;
  // Texture side: the largest power of two up to 512 that is not wider than the image, so texels per
  // pixel stay alike and small test renders do not pay for the 8 x 8 patchwork floor at full size.
  texture_options.size = 512;
  while (texture_options.size > 64 && texture_options.size > options.width) texture_options.size /= 2;
  TextureBank bank(texture_options);
  const Rng root(options.seed);
  Rng scene_rng = root.Fork(1);
  TabletopSceneOptions scene_options;
  scene_options.min_objects = 14;
  scene_options.max_objects = 20;
  scene_options.floating_probability = 0.15;
  scene_options.max_walls = 2;
  scene_options.min_object_size = 0.25f;
  scene_options.max_object_size = 0.8f;
  // No repeated tiles: real surfaces do not repeat, and tiles defeat COLMAP (TabletopSceneOptions).
  scene_options.single_tile = true;
  scene_options.backdrop_patches = 8;  // 8 x 8 textures of 512 over the floor: 180-440 texels per unit
  const Eigen::Matrix3d K = IntrinsicsFromFov(options.width, options.height, 55);
  const double cluster = scene_options.cluster_radius + 0.5 * scene_options.max_object_size;
  const double distance = cluster / std::tan(std::atan(0.5 * options.height / K(1, 1))) * 0.95;
  // Floor and walls reach beyond the camera ring, so no camera stands behind a wall.
  scene_options.floor_size = static_cast<float>(2 * (distance + cluster));
  const Scene scene = GenerateTabletopScene(scene_options, bank, scene_rng);
  Rng rig_rng = root.Fork(2);
  RingRigOptions rig;
  rig.num_views = options.num_views;
  rig.min_elevation_deg = rig.max_elevation_deg = 32;
  rig.radius = distance;
  rig.position_jitter = 0.02;
  rig.target_jitter = 0.02;
  const std::vector<PinholeCamera> cameras =
      MakeRingRig(rig, scene.focus.cast<double>(), options.width, options.height, K, rig_rng);
  Rng light_rng = root.Fork(3);
  const Lighting lighting = RandomLighting(scene, false, light_rng);
  const Renderer renderer(scene);
  RenderOptions render;
  render.supersample = options.supersample;
  CameraEffects effects;  // a good camera: faint noise; the JPEG file itself adds the compression
  if (options.camera_effects) effects.noise_sigma = 1.0;
  std::vector<cv::Mat> depths, images;
  io::PointCloud cloud;
  const double voxel = scene.radius / 150;
  ProgressReporter progress("view", options.num_views);
  for (int v = 0; v < options.num_views; ++v) {
    const GeometryBuffer g = renderer.Trace(cameras[v], render);
    Rng noise_rng = root.Fork(1000 + v);
    const cv::Mat image =
        ApplyCameraEffects(renderer.Shade(g, lighting, render), lighting.NominalExposure(), effects, noise_rng);
    io::WriteImageRgb(JoinPath(out, Format("images/%08d.jpg", v)), image);
    io::WritePfm(JoinPath(out, Format("depth_gt/%08d.pfm", v)), g.depth);
    const auto [dmin, dmax] = DepthRange(g.depth, 0.05);
    io::WriteMvsnetCamera(JoinPath(out, Format("cams/%08d_cam.txt", v)),
                          internal::ToMvsnetCamera(cameras[v], 1.0, dmin, dmax));
    const io::PointCloud view_cloud = BackprojectDepth(cameras[v], g.depth, image, 2);
    cloud.points.insert(cloud.points.end(), view_cloud.points.begin(), view_cloud.points.end());
    cloud.colors.insert(cloud.colors.end(), view_cloud.colors.begin(), view_cloud.colors.end());
    cloud = VoxelDownsample(cloud, voxel);
    depths.push_back(g.depth);
    images.push_back(image);
    progress.Step(Format("%08d.jpg", v));
  }
  io::WritePairFile(JoinPath(out, "pair.txt"), ComputeViewPairs(cameras, depths, 10));
  const io::SparseModel model = MakeSparseModel(cameras, depths, images, scene.radius / 60);
  io::WriteSparseModelText(JoinPath(out, "sparse_gt"), model);
  io::WritePointCloudPly(JoinPath(out, "gt_points.ply"), cloud);
  io::WriteTriangleMeshPly(JoinPath(out, "gt_mesh.ply"), SceneToMesh(scene));
  WriteFileAtomically(JoinPath(out, "README.txt"), [](std::ostream& s) { s << kReadme; }, false);
  LOG_INFO << "Demo scene: " << options.num_views << " views, " << scene.objects.size() << " objects, "
           << model.points3D.size() << " GT sparse points, " << cloud.size() << " GT cloud points, "
           << FormatDuration(timer.ElapsedSeconds());
}

}  // namespace igev::synthetic
