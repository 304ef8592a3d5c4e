#include "report/report_fixture.h"

#include <Eigen/Geometry>
#include <cmath>
#include <limits>
#include <vector>

#include <nlohmann/json.hpp>
#include <opencv2/imgproc.hpp>

#include "io/base/file_util.h"
#include "io/colmap_model.h"
#include "io/depth_io.h"
#include "io/image_io.h"
#include "io/mvsnet_io.h"
#include "io/point_cloud.h"
#include "report/report.h"

namespace igev::report::testing {
namespace {

using nlohmann::json;
using Rgb = std::array<uint8_t, 3>;

constexpr double kFloorZ = -1.0, kFloorHalf = 3.0;

// Texture of the scene: hue bands on the ball, a chequerboard with a gradient on the floor.
Rgb SurfaceColor(const Eigen::Vector3d& p, bool ball) {
  if (ball) {
    const double lon = std::atan2(p.y(), p.x()) / (2 * M_PI) + 0.5;
    const double lat = std::asin(std::clamp(p.z(), -1.0, 1.0)) / M_PI + 0.5;
    const bool band = (static_cast<int>(std::floor(lat * 8)) + static_cast<int>(std::floor(lon * 12))) % 2 == 0;
    const double h = lon * 6;
    const double f = h - std::floor(h);
    double r = 0, g = 0, b = 0;
    switch (static_cast<int>(std::floor(h)) % 6) {
      case 0: r = 1, g = f; break;
      case 1: r = 1 - f, g = 1; break;
      case 2: g = 1, b = f; break;
      case 3: g = 1 - f, b = 1; break;
      case 4: r = f, b = 1; break;
      default: r = 1, b = 1 - f; break;
    }
    const double v = band ? 0.95 : 0.55;
    return {static_cast<uint8_t>(40 + 200 * r * v), static_cast<uint8_t>(40 + 200 * g * v),
            static_cast<uint8_t>(40 + 200 * b * v)};
  }
  const bool dark = (static_cast<int>(std::floor(p.x() * 2 + 10)) + static_cast<int>(std::floor(p.y() * 2 + 10))) % 2;
  const double t = (p.x() + kFloorHalf) / (2 * kFloorHalf);
  const double base = dark ? 70 : 190;
  return {static_cast<uint8_t>(base + 40 * t), static_cast<uint8_t>(base), static_cast<uint8_t>(base + 40 * (1 - t))};
}

struct Hit {
  double s = std::numeric_limits<double>::infinity();  // ray parameter (= camera depth for K^-1 rays)
  bool ball = false;
  Eigen::Vector3d p, normal;
};

Hit Intersect(const Eigen::Vector3d& origin, const Eigen::Vector3d& dir) {
  Hit hit;
  const double b = origin.dot(dir), a = dir.squaredNorm(), c = origin.squaredNorm() - 1.0;
  const double disc = b * b - a * c;
  if (disc >= 0) {
    const double s = (-b - std::sqrt(disc)) / a;
    if (s > 0) {
      hit.s = s;
      hit.ball = true;
    }
  }
  if (dir.z() < 0) {
    const double s = (kFloorZ - origin.z()) / dir.z();
    const Eigen::Vector3d p = origin + s * dir;
    if (s > 0 && s < hit.s && std::abs(p.x()) <= kFloorHalf && std::abs(p.y()) <= kFloorHalf) {
      hit.s = s;
      hit.ball = false;
    }
  }
  if (std::isfinite(hit.s)) {
    hit.p = origin + hit.s * dir;
    hit.normal = hit.ball ? hit.p.normalized() : Eigen::Vector3d(0, 0, 1);
  }
  return hit;
}

struct FixtureCamera {
  std::string name;
  Eigen::Matrix3d R;  // world to camera
  Eigen::Vector3d t, C;
};

std::vector<FixtureCamera> Cameras(int n) {
  std::vector<FixtureCamera> cams;
  const Eigen::Vector3d target(0, 0, -0.3), world_up(0, 0, 1);
  for (int i = 0; i < n; ++i) {
    const double a = 2 * M_PI * i / n + 0.4;
    FixtureCamera cam;
    char name[32];
    std::snprintf(name, sizeof(name), "view_%02d.jpg", i);
    cam.name = name;
    if (i == 3) cam.name = "view 03.jpg";       // a space: the page must encode it
    if (i == 5) cam.name = "sub/view_05.png";   // a subfolder: stems flatten it
    cam.C = Eigen::Vector3d(4.2 * std::cos(a), 4.2 * std::sin(a), 1.6 + 0.3 * (i % 2));
    const Eigen::Vector3d f = (target - cam.C).normalized();
    const Eigen::Vector3d right = f.cross(world_up).normalized();
    const Eigen::Vector3d down = f.cross(right);
    cam.R.row(0) = right;
    cam.R.row(1) = down;
    cam.R.row(2) = f;
    cam.t = -cam.R * cam.C;
    cams.push_back(cam);
  }
  return cams;
}

std::string Stem(const std::string& name) {
  std::string stem = name.substr(0, name.find_last_of('.'));
  std::replace(stem.begin(), stem.end(), '/', '_');
  return stem;
}

void WriteText(const std::string& path, const std::string& text) {
  CreateDirs(std::filesystem::path(path).parent_path().string());
  WriteFileAtomically(path, [&](std::ostream& out) { out << text; }, false);
}

Rgb ErrorColor(double d, double saturation) {
  const double t = std::clamp(d / saturation, 0.0, 1.0);
  return {255, static_cast<uint8_t>(255 * (1 - t)), static_cast<uint8_t>(255 * (1 - t))};
}

// A small colourised map (gradient + rings) standing in for an evaluation's PNG.
void WriteMapPng(const std::string& path, int w, int h, double phase) {
  cv::Mat map(h, w, CV_32FC1);
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      map.at<float>(y, x) = static_cast<float>(1 + std::sin(0.2 * x + phase) * std::cos(0.15 * y) + x / double(w));
    }
  }
  CreateDirs(std::filesystem::path(path).parent_path().string());
  io::WriteImageRgb(path, io::ColorizeMap(map, 0, 3));
}

// The pinhole intrinsics of every fixture view.
Eigen::Matrix3d FixtureIntrinsics(const FixtureOptions& o) {
  Eigen::Matrix3d K = Eigen::Matrix3d::Identity();
  K(0, 0) = K(1, 1) = 0.9 * o.width;
  K(0, 2) = o.width / 2.0;
  K(1, 2) = o.height / 2.0;
  return K;
}

// Ray-traces every view: its image, depth and confidence maps, previews and cam file; adds it to
// the model and its entries to the depth and fusion summaries.
void WriteFixtureViews(const std::string& ws, const std::vector<FixtureCamera>& cams, const FixtureOptions& o,
                       io::SparseModel* model, json* depth_views, json* fusion_views) {
  const Eigen::Matrix3d K = FixtureIntrinsics(o);
  const Eigen::Matrix3d Kinv = K.inverse();
  for (size_t i = 0; i < cams.size(); ++i) {
    const FixtureCamera& cam = cams[i];
    cv::Mat image(o.height, o.width, CV_8UC3), depth(o.height, o.width, CV_32FC1, cv::Scalar(0)),
        conf(o.height, o.width, CV_32FC1, cv::Scalar(0));
    double conf_sum = 0, dmin = 1e9, dmax = 0;
    int valid = 0;
    for (int y = 0; y < o.height; ++y) {
      for (int x = 0; x < o.width; ++x) {
        const Eigen::Vector3d ray_cam = Kinv * Eigen::Vector3d(x + 0.5, y + 0.5, 1.0);
        const Hit hit = Intersect(cam.C, cam.R.transpose() * ray_cam);
        auto& px = image.at<cv::Vec3b>(y, x);
        if (!std::isfinite(hit.s)) {
          px = cv::Vec3b(150, 170, 200);
          continue;
        }
        const Rgb c = SurfaceColor(hit.p, hit.ball);
        const double shade = 0.6 + 0.4 * std::max(0.0, hit.normal.dot(Eigen::Vector3d(0.3, 0.2, 0.9).normalized()));
        px = cv::Vec3b(static_cast<uint8_t>(c[0] * shade), static_cast<uint8_t>(c[1] * shade),
                       static_cast<uint8_t>(c[2] * shade));
        depth.at<float>(y, x) = static_cast<float>(hit.s);
        const double facing = std::abs(hit.normal.dot((cam.C - hit.p).normalized()));
        conf.at<float>(y, x) = static_cast<float>(0.4 + 0.6 * facing);
        conf_sum += conf.at<float>(y, x);
        dmin = std::min(dmin, hit.s);
        dmax = std::max(dmax, hit.s);
        ++valid;
      }
    }
    const std::string stem = Stem(cam.name);
    CreateDirs(std::filesystem::path(JoinPath(ws, "images/" + cam.name)).parent_path().string());
    io::WriteImageRgb(JoinPath(ws, "images/" + cam.name), image);
    CreateDirs(JoinPath(ws, "depth_maps"));
    CreateDirs(JoinPath(ws, "confidence_maps"));
    CreateDirs(JoinPath(ws, "previews"));
    CreateDirs(JoinPath(ws, "cams"));
    io::WritePfm(JoinPath(ws, "depth_maps/" + stem + ".pfm"), depth);
    io::WritePfm(JoinPath(ws, "confidence_maps/" + stem + ".pfm"), conf);
    io::WriteImageRgb(JoinPath(ws, "previews/" + stem + "_depth.png"), io::ColorizeMap(depth));
    io::WriteImageRgb(JoinPath(ws, "previews/" + stem + "_confidence.png"), io::ColorizeMap(conf, 0, 1));
    io::MvsnetCamera mvs_cam;
    mvs_cam.extrinsic.topLeftCorner<3, 3>() = cam.R;
    mvs_cam.extrinsic.topRightCorner<3, 1>() = cam.t;
    mvs_cam.intrinsic = K;
    mvs_cam.depth_tokens = {dmin * 0.8, dmax * 1.2};
    io::WriteMvsnetCamera(JoinPath(ws, "cams/" + stem + "_cam.txt"), mvs_cam);

    io::Image img;
    img.image_id = static_cast<io::image_t>(i + 1);
    img.camera_id = 1;
    img.name = cam.name;
    const Eigen::Quaterniond q(cam.R);
    img.qvec = Eigen::Vector4d(q.w(), q.x(), q.y(), q.z());
    img.tvec = cam.t;
    model->images[img.image_id] = img;

    const double fraction = static_cast<double>(valid) / (o.width * o.height);
    depth_views->push_back({{"name", cam.name}, {"status", i == 4 ? "skipped (exists)" : "done"},
                           {"seconds", 1.2 + 0.1 * i}, {"iterations_run", 16}, {"depth_min", dmin * 0.8},
                           {"depth_max", dmax * 1.2}, {"valid_fraction", fraction},
                           {"mean_confidence", valid ? conf_sum / valid : 0.0}, {"width", o.width}, {"height", o.height}});
    fusion_views->push_back({{"id", i}, {"name", cam.name}, {"fused", true}, {"num_sources", 4}, {"width", o.width},
                            {"height", o.height}, {"kept", static_cast<int>(valid * 0.3)}, {"kept_ratio", 0.3 * fraction}});
  }
}

// The fused cloud: the floor on a grid and the ball on a Fibonacci lattice, in the scene's colours.
io::PointCloud FixtureFusedCloud(const FixtureOptions& o) {
  io::PointCloud fused;
  const int n = o.floor_points_per_axis;
  for (int iy = 0; iy < n; ++iy) {
    for (int ix = 0; ix < n; ++ix) {
      const Eigen::Vector3d p(-kFloorHalf + 2 * kFloorHalf * (ix + 0.5) / n, -kFloorHalf + 2 * kFloorHalf * (iy + 0.5) / n,
                              kFloorZ);
      fused.points.push_back(p.cast<float>());
      fused.normals.push_back(Eigen::Vector3f(0, 0, 1));
      fused.colors.push_back(SurfaceColor(p, false));
    }
  }
  const int m = n * n * 3 / 4;
  for (int k = 0; k < m; ++k) {
    const double z = 1 - 2 * (k + 0.5) / m, r = std::sqrt(1 - z * z), phi = k * M_PI * (3 - std::sqrt(5.0));
    const Eigen::Vector3d p(r * std::cos(phi), r * std::sin(phi), z);
    fused.points.push_back(p.cast<float>());
    fused.normals.push_back(p.cast<float>());
    fused.colors.push_back(SurfaceColor(p, true));
  }
  return fused;
}


// The sparse model: every 40th fused point, tracked in the views that see it unoccluded.
void AddSparsePoints(const io::PointCloud& fused, const FixtureOptions& o, io::SparseModel* model) {
  const Eigen::Matrix3d K = FixtureIntrinsics(o);
  uint64_t next_id = 1;
  for (size_t k = 0; k < fused.size(); k += 40) {
    const Eigen::Vector3d X = fused.points[k].cast<double>();
    io::Point3D point;
    point.point3D_id = next_id;
    point.xyz = X;
    point.rgb = Eigen::Matrix<uint8_t, 3, 1>(fused.colors[k][0], fused.colors[k][1], fused.colors[k][2]);
    point.error = 0.35 + 0.2 * std::sin(static_cast<double>(k));
    std::vector<std::pair<io::image_t, Eigen::Vector2d>> seen;
    for (auto& [id, image] : model->images) {
      const Eigen::Vector3d pc = image.R() * X + image.tvec;
      if (pc.z() <= 0) continue;
      const Eigen::Vector3d uv = K * (pc / pc.z());
      if (uv.x() < 0 || uv.y() < 0 || uv.x() >= o.width || uv.y() >= o.height) continue;
      const Eigen::Vector3d C = image.ProjectionCenter();
      const Hit hit = Intersect(C, X - C);
      if (std::abs(hit.s - 1.0) > 1e-6) continue;  // something nearer is in the way
      seen.push_back({id, uv.head<2>()});
    }
    if (seen.size() < 2) continue;
    for (const auto& [id, uv] : seen) {
      io::Image& image = model->images[id];
      io::Point2D p2;
      p2.xy = uv;
      p2.point3D_id = point.point3D_id;
      point.track.push_back({id, static_cast<uint32_t>(image.points2D.size())});
      image.points2D.push_back(p2);
    }
    model->points3D[point.point3D_id] = point;
    ++next_id;
  }
}


// The summaries and logs as the pipeline writes them.
void WriteFixtureSummaries(const std::string& ws, size_t num_views, size_t num_points, size_t num_sparse_points,
                           const json& depth_views, const json& fusion_views) {
  const json depth_summary = {{"weights", "data/models/igev_mvs.ckpt"}, {"iterations", 16}, {"num_views", 5},
                              {"device", "cpu"}, {"bf16", false}, {"adaptive_threshold", 0.0}, {"threads", 2},
                              {"views", depth_views}};
  WriteText(JoinPath(ws, "depth_summary.json"), depth_summary.dump(2) + "\n");
  const json fusion_summary = {{"mode", "dynamic"}, {"dynamic_search", true}, {"log_scale", -0.5},
                               {"options", {{"min_confidence", 0.9}, {"min_texture", 1.0}, {"max_source_views", 10}}},
                               {"num_points", num_points}, {"num_reference_views", num_views},
                               {"mean_kept_ratio", 0.25}, {"seconds", 3.4}, {"passes", 2}, {"views", fusion_views}};
  WriteText(JoinPath(ws, "fusion_summary.json"), fusion_summary.dump(2) + "\n");
  WriteText(JoinPath(ws, "logs/colmap_feature_extractor.log"),
            "==============================================================================\n"
            "Feature extraction\n==============================================================================\n"
            "Processed file [1/6]\nElapsed time: 0.052 [minutes]\n");
  WriteText(JoinPath(ws, "logs/colmap_exhaustive_matcher.log"), "Matching block [1/1, 1/1] in 0.412s\nElapsed time: 0.011 [minutes]\n");
  WriteText(JoinPath(ws, "logs/colmap_mapper.log"), "Bundle adjustment report\nElapsed time: 0.094 [minutes]\n");
  WriteText(JoinPath(ws, "logs/colmap_feature_extractor.done"), "ok\n");
  WriteText(JoinPath(ws, "logs/colmap_models.json"),
            json({{"chosen", JoinPath(ws, "sparse_distorted/attempt_2/0")},
                  {"rule", "most registered images, then most 3-D points, then lowest mean reprojection error"},
                  {"candidates", {{{"path", JoinPath(ws, "sparse_distorted/attempt_1/0")}, {"attempt", 1},
                                   {"registered_images", num_views - 1}, {"points", num_sparse_points - 20},
                                   {"mean_reprojection_error_px", 0.52}, {"mean_track_length", 3.1}},
                                  {{"path", JoinPath(ws, "sparse_distorted/attempt_2/0")}, {"attempt", 2},
                                   {"registered_images", num_views}, {"points", num_sparse_points},
                                   {"mean_reprojection_error_px", 0.48}, {"mean_track_length", 3.3}}}}})
                    .dump(2));
  RecordRunTimes(ws, {{"COLMAP sparse reconstruction", 9.8}, {"IGEV-MVS depth maps", 7.9}, {"fusion", 3.6},
                      {"Poisson mesh", 2.1}});

}

// The mesh: a UV sphere (the ball) and the floor as two triangles, with vertex colours.
io::TriangleMesh FixtureMesh() {
  io::TriangleMesh mesh;
  const int rings = 12, segments = 24;
  for (int r = 0; r <= rings; ++r) {
    for (int s = 0; s < segments; ++s) {
      const double theta = M_PI * r / rings, phi = 2 * M_PI * s / segments;
      const Eigen::Vector3d p(std::sin(theta) * std::cos(phi), std::sin(theta) * std::sin(phi), std::cos(theta));
      mesh.vertices.push_back(p.cast<float>());
      mesh.vertex_colors.push_back(SurfaceColor(p, true));
    }
  }
  for (int r = 0; r < rings; ++r) {
    for (int s = 0; s < segments; ++s) {
      const int a = r * segments + s, b = r * segments + (s + 1) % segments, c = a + segments, d = b + segments;
      mesh.triangles.push_back(Eigen::Vector3i(a, c, b));
      mesh.triangles.push_back(Eigen::Vector3i(b, c, d));
    }
  }
  const int base = static_cast<int>(mesh.vertices.size());
  for (const auto& xy : {Eigen::Vector2f(-3, -3), Eigen::Vector2f(3, -3), Eigen::Vector2f(3, 3), Eigen::Vector2f(-3, 3)}) {
    mesh.vertices.push_back(Eigen::Vector3f(xy.x(), xy.y(), static_cast<float>(kFloorZ)));
    mesh.vertex_colors.push_back({160, 160, 170});
  }
  mesh.triangles.push_back(Eigen::Vector3i(base, base + 1, base + 2));
  mesh.triangles.push_back(Eigen::Vector3i(base, base + 2, base + 3));
  return mesh;
}


// The aligned folder: a Sim(3) into a "reference" frame, the cloud there coloured by a made-up
// distance to the truth, and the tables.
void WriteFixtureAligned(const std::string& ws, const std::string& aligned, const std::vector<FixtureCamera>& cams,
                         const io::PointCloud& fused) {
  CreateDirs(aligned);
  const double scale = 2.0;
  const Eigen::Matrix3d Rz = Eigen::AngleAxisd(M_PI / 6, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  const Eigen::Vector3d tr(1, 2, 3);
  Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
  T.topLeftCorner<3, 3>() = scale * Rz;
  T.topRightCorner<3, 1>() = tr;
  io::PointCloud error_cloud;
  for (size_t k = 0; k < fused.size(); k += 2) {
    const Eigen::Vector3d p = fused.points[k].cast<double>();
    const double d = 0.05 * std::abs(std::sin(3 * p.x()) * std::cos(2 * p.y())) * (p.z() > kFloorZ + 1e-3 ? 0.4 : 1.0);
    error_cloud.points.push_back((scale * Rz * p + tr).cast<float>());
    error_cloud.colors.push_back(ErrorColor(d, 0.05));
  }
  io::WritePointCloudPly(JoinPath(aligned, "pred_error.ply"), error_cloud);
  json matrix = json::array();
  for (int r = 0; r < 4; ++r) matrix.push_back({T(r, 0), T(r, 1), T(r, 2), T(r, 3)});
  json per_camera = json::array();
  for (size_t i = 0; i < cams.size(); ++i) {
    per_camera.push_back({{"name", cams[i].name}, {"center_error", 0.002 + 0.0005 * i},
                          {"center_error_relative", (0.002 + 0.0005 * i) / 8.4}, {"angular_error_deg", 0.05 + 0.01 * i},
                          {"outlier", false}});
  }
  const json alignment = {{"model", JoinPath(ws, "sparse")}, {"reference", "scene/cams"}, {"reference_format", "mvsnet"},
                          {"num_model_images", cams.size()}, {"num_reference_cameras", cams.size()},
                          {"num_matched", cams.size()}, {"num_outliers", 0}, {"scene_size", 8.4},
                          {"transform", {{"scale", scale}, {"rotation_angle_deg", 30.0}, {"matrix", matrix}}},
                          {"center_error", {{"all", {{"median", 0.0032}, {"max", 0.0045}, {"mean", 0.0033}, {"count", cams.size()}}}}},
                          {"center_error_relative", {{"median", 0.0032 / 8.4}, {"max", 0.0045 / 8.4}}},
                          {"angular_error_deg", {{"all", {{"median", 0.07}, {"max", 0.1}, {"mean", 0.075}, {"count", cams.size()}}}}},
                          {"cameras", per_camera}};
  WriteText(JoinPath(aligned, "alignment.json"), alignment.dump(2) + "\n");
  const json cloud_eval = {{"prediction", JoinPath(aligned, "fused_aligned.ply")}, {"ground_truth", "scene/gt_points.ply"},
                           {"resolution", 0.005}, {"num_prediction", fused.size()}, {"num_ground_truth", 50000},
                           {"num_prediction_used", error_cloud.size()}, {"num_ground_truth_used", 48000},
                           {"accuracy_mean", 0.0081}, {"accuracy_median", 0.0054}, {"completeness_mean", 0.0123},
                           {"completeness_median", 0.0071},
                           {"thresholds", {{{"threshold", 0.01}, {"precision", 0.61}, {"recall", 0.52}, {"fscore", 0.561}},
                                           {{"threshold", 0.02}, {"precision", 0.83}, {"recall", 0.74}, {"fscore", 0.782}},
                                           {{"threshold", 0.05}, {"precision", 0.95}, {"recall", 0.9}, {"fscore", 0.924}}}}};
  WriteText(JoinPath(aligned, "cloud_eval.json"), cloud_eval.dump(2) + "\n");
}

}  // namespace

void WriteFixtureWorkspace(const std::string& ws, const std::string& aligned, const FixtureOptions& o) {
  CreateDirs(ws);
  const std::vector<FixtureCamera> cams = Cameras(o.num_views);
  const Eigen::Matrix3d K = FixtureIntrinsics(o);
  io::SparseModel model;
  io::Camera camera;
  camera.camera_id = 1;
  camera.model_id = static_cast<int>(io::CameraModelId::kPinhole);
  camera.width = o.width;
  camera.height = o.height;
  camera.params = {K(0, 0), K(1, 1), K(0, 2), K(1, 2)};
  model.cameras[1] = camera;
  json depth_views = json::array(), fusion_views = json::array();
  WriteFixtureViews(ws, cams, o, &model, &depth_views, &fusion_views);
  const io::PointCloud fused = FixtureFusedCloud(o);
  io::WritePointCloudPly(JoinPath(ws, "fused.ply"), fused);
  AddSparsePoints(fused, o, &model);
  CreateDirs(JoinPath(ws, "sparse"));
  io::WriteSparseModelBinary(JoinPath(ws, "sparse"), model);
  WriteFixtureSummaries(ws, cams.size(), fused.size(), model.points3D.size(), depth_views, fusion_views);
  io::WriteTriangleMeshPly(JoinPath(ws, "meshed-poisson.ply"), FixtureMesh());
  if (!aligned.empty()) WriteFixtureAligned(ws, aligned, cams, fused);
}

void WriteFixtureStereoEval(const std::string& dir) {
  CreateDirs(dir);
  const std::vector<std::string> pairs = {"Adirondack", "Jadeplant (hard)", "Motorcycle"};
  json results = json::array();
  int k = 0;
  for (const std::string& pair : pairs) {
    std::string safe = pair;
    for (char& c : safe) {
      if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-' || c == '.')) c = '_';
    }
    WriteMapPng(JoinPath(dir, "gt/" + safe + "_disp.png"), 96, 64, 0.0);
    for (const std::string method : {"sgbm", "igev"}) {
      ++k;
      WriteMapPng(JoinPath(dir, method + "/" + safe + "_error.png"), 96, 64, k);
      WriteMapPng(JoinPath(dir, method + "/" + safe + "_disp.png"), 96, 64, 0.5 * k);
      const json values = {{"pixels", 6000}, {"images", 1}, {"epe", 0.5 + 0.37 * k}, {"bad1", 10.0 + k},
                           {"bad2", 5.0 + 0.9 * (k % 4)}, {"bad3", 3.0 + 0.4 * k}, {"bad4", 2.0 + 0.2 * k},
                           {"d1_kitti", 2.5 + 0.1 * k}, {"d1_3px", 3.0 + 0.4 * k}};
      results.push_back({{"pair", pair}, {"method", method}, {"ok", true}, {"width", 96}, {"height", 64},
                         {"seconds", 0.4 * k}, {"all", values}, {"noc", values}});
    }
  }
  results.push_back({{"pair", "Broken"}, {"method", "igev"}, {"ok", false}, {"error", "Broken/im1.png: cannot open"}});
  const json summary_values = {{"epe", 1.1}, {"bad1", 12.0}, {"bad2", 6.0}, {"bad3", 4.0}, {"bad4", 3.0}, {"d1_kitti", 3.0}};
  const json j = {{"dataset", "middlebury2014"}, {"root", "../shared/data/middlebury2014-Q"}, {"pairs", pairs},
                  {"results", results},
                  {"summaries", {{{"method", "sgbm"}, {"description", "OpenCV SGBM"}, {"num_ok", 3}, {"num_failed", 0},
                                  {"mean_seconds", 0.8}, {"all", {{"mean", summary_values}, {"pooled", summary_values}}}},
                                 {{"method", "igev"}, {"description", "IGEV-Stereo"}, {"num_ok", 3}, {"num_failed", 1},
                                  {"mean_seconds", 1.6}, {"all", {{"mean", summary_values}, {"pooled", summary_values}}}}}},
                  {"num_failed", 1}};
  WriteText(JoinPath(dir, "stereo_eval.json"), j.dump(2) + "\n");
}

void WriteFixtureDtuEval(const std::string& dir) {
  CreateDirs(dir);
  json scans = json::array();
  for (int scan : {1, 4}) {
    for (const char* kind : {"d2s", "s2d"}) {
      io::PointCloud cloud;
      for (int i = 0; i < 4000; ++i) {
        const double u = (i % 80) / 80.0, v = (i / 80) / 50.0;
        const Eigen::Vector3d p(100 * u, 80 * v, 10 * std::sin(6 * u + scan) * std::cos(4 * v));
        cloud.points.push_back(p.cast<float>());
        const double t = std::abs(std::sin(9 * u * v + scan));
        cloud.colors.push_back({static_cast<uint8_t>(255 * t), 40, static_cast<uint8_t>(255 * (1 - t))});
      }
      char name[64];
      std::snprintf(name, sizeof(name), "vis_%03d_%s.ply", scan, kind);
      io::WritePointCloudPly(JoinPath(dir, name), cloud);
    }
    scans.push_back({{"scan", scan}, {"status", "ok"}, {"prediction", "igev_mvs" + std::to_string(scan) + "_l3.ply"},
                     {"seconds", 12.5 + scan}, {"accuracy", 0.35 + 0.01 * scan}, {"completeness", 0.31 - 0.01 * scan},
                     {"overall", 0.33}, {"accuracy_median", 0.2}, {"completeness_median", 0.18}});
  }
  scans.push_back({{"scan", 9}, {"status", "failed"}, {"prediction", "igev_mvs009_l3.ply"}, {"seconds", 0.0},
                   {"error", "igev_mvs009_l3.ply: cannot open"}});
  const json j = {{"options", {{"gt_dir", "dtu_eval"}, {"mode", "pcd"}, {"downsample_density", 0.2}, {"patch_size", 60},
                               {"max_dist", 20}, {"visualize_threshold", 10}}},
                  {"scans", scans},
                  {"mean", {{"num_scored", 2}, {"num_failed", 1}, {"accuracy", 0.375}, {"completeness", 0.285}, {"overall", 0.33}}}};
  WriteText(JoinPath(dir, "dtu_eval.json"), j.dump(2) + "\n");
}

void WriteFixtureMvsEval(const std::string& dir) {
  CreateDirs(dir);
  json results = json::array(), sets = json::array();
  int k = 0;
  for (const std::string set : {"tsukuba", "teddy"}) {
    WriteMapPng(JoinPath(dir, set + "/gt_disp.png"), 96, 72, 0.0);
    sets.push_back({{"name", set}, {"layout", set == "tsukuba" ? "tsukuba" : "middlebury2003"}, {"views", 5},
                    {"reference", 2}, {"width", 96}, {"height", 72}, {"evaluated_pixels", 6000}});
    for (const std::string method : {"igev-mvs", "sgbm"}) {
      ++k;
      WriteMapPng(JoinPath(dir, set + "/" + method + "_error.png"), 96, 72, k);
      WriteMapPng(JoinPath(dir, set + "/" + method + "_disp.png"), 96, 72, 0.3 * k);
      results.push_back({{"set", set}, {"method", method}, {"ok", true}, {"pixels", 6000}, {"bad1", 20.0 - 3 * k},
                         {"bad2", 8.0 - k}, {"bad3", 4.0 - 0.5 * k}, {"bad4", 2.5 - 0.3 * k}, {"epe", 0.9 - 0.1 * k},
                         {"abs_rel", 0.1 - 0.01 * k}, {"seconds", 2.0 * k}});
    }
  }
  const json j = {{"cameras", {{"focal", 400.0}, {"min_disparity", 2.0}, {"max_disparity", 20.0}}}, {"mask", ""},
                  {"sets", sets}, {"results", results}, {"methods", {"igev-mvs: IGEV-MVS", "sgbm: OpenCV SGBM"}},
                  {"num_failed", 0}};
  WriteText(JoinPath(dir, "mvs_eval.json"), j.dump(2) + "\n");
}

}  // namespace igev::report::testing
