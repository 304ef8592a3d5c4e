// report.html of a workspace (report.h). Inputs, all optional, in the layout of `igev_mvs run`:
//   sparse/ or sparse/0/   COLMAP model (io/colmap_model.h): cameras as frusta, sparse points, figures
//   images/<name>          the undistorted images (gallery, camera panel)
//   fused.ply              the fused cloud (io/point_cloud.h: x y z, normals, rgb)
//   cams/<stem>_cam.txt, depth_maps/<stem>.pfm, confidence_maps/<stem>.pfm   the confidence colours
//   previews/<stem>_{depth,confidence}.png                                    gallery
//   depth_summary.json     per view: status, seconds, iterations_run, depth range, valid fraction,
//                          mean confidence, size (mvs/pipeline/depth_estimator.cc)
//   fusion_summary.json    mode, points, per-view kept pixels (fusion/fusion_io.cc)
//   meshed-poisson.ply     the mesh, loaded on request
//   logs/run_times.json    stage times of `igev_mvs run` (RecordRunTimes)
//   logs/colmap_<step>.log COLMAP's output; its last "Elapsed time: X [minutes]" line is the step's time
//   logs/colmap_models.json  the mapper models considered and the one kept (mvs/pipeline/colmap_runner.h)
//   <aligned>/alignment.json, cloud_eval.json, pred_error.ply   igev_align and igev_eval_cloud
// <stem> is the image name with '/' replaced by '_' and its extension removed (mvs/pipeline/depth_outputs.h).
#include <Eigen/Geometry>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <map>
#include <tuple>
#include <sstream>

#include <opencv2/imgproc.hpp>

#include "io/base/check.h"
#include "io/base/file_util.h"
#include "io/base/logging.h"
#include "io/colmap_model.h"
#include "io/depth_io.h"
#include "io/image_io.h"
#include "io/mvsnet_io.h"
#include "io/point_cloud.h"
#include "mvs/pipeline/depth_outputs.h"
#include "report/cloud_pack.h"
#include "report/html.h"
#include "report/report.h"
#include "report/report_util.h"
#include "report/workspace_parts.h"

namespace igev::report {
namespace fs = std::filesystem;
using internal::Num;
using internal::ReadJsonFile;
using internal::Str;
using internal::WorkspaceInputs;
using internal::WorkspaceScene;
using internal::WorkspaceView;
using mvs::ViewStem;  // the output file stem of a view, as igev_mvs depth names its maps
using nlohmann::json;

namespace {

json Vec(const Eigen::Vector3d& v) { return json::array({v.x(), v.y(), v.z()}); }

// Reads <dir>/<name> when it exists; json() otherwise (a damaged file throws DataError).
json OptionalJson(const std::string& dir, const std::string& name) {
  const std::string path = JoinPath(dir, name);
  return FileExists(path) ? ReadJsonFile(path) : json();
}

// Writes a thumbnail of `source` (longer side `size`) to <dir>/<relative> unless an existing one is
// newer than the source. Returns false (and adds a note) when the source cannot be read.
bool Thumbnail(const std::string& source, const std::string& dir, const std::string& relative, int size,
               std::set<std::string>* written, std::vector<std::string>* notes) {
  const std::string target = JoinPath(dir, relative);
  std::error_code ec;
  if (FileExists(target) && fs::last_write_time(target, ec) >= fs::last_write_time(source, ec) && !ec) {
    written->insert(relative);
    return true;
  }
  try {
    const cv::Mat image = io::ReadImageRgb(source);
    const double scale = std::min(1.0, static_cast<double>(size) / std::max(image.cols, image.rows));
    cv::Mat small;
    cv::resize(image, small, cv::Size(std::max(1, static_cast<int>(std::lround(image.cols * scale))),
                                      std::max(1, static_cast<int>(std::lround(image.rows * scale)))),
               0, 0, cv::INTER_AREA);
    CreateDirs(fs::path(target).parent_path().string());
    io::WriteImageRgb(target, small);
    written->insert(relative);
    return true;
  } catch (const Error& e) {
    notes->push_back(std::string("no thumbnail: ") + e.what());
    return false;
  }
}

// Per-point confidence of `cloud`: the mean confidence of the depth maps that see the point within
// `tolerance` (relative) of their depth; NaN where none does. Views without a cam, depth or
// confidence file are skipped. Returns the number of views used.
int PointConfidences(const std::string& ws, const std::vector<WorkspaceView>& views, const ReportCloud& cloud, double tolerance,
                     std::vector<float>* out) {
  std::vector<float> sum(cloud.size(), 0.0f);
  std::vector<uint16_t> count(cloud.size(), 0);
  int used = 0;
  for (const WorkspaceView& view : views) {
    const std::string stem = ViewStem(view.name);
    const std::string cam_path = JoinPath(ws, "cams/" + stem + "_cam.txt");
    const std::string depth_path = JoinPath(ws, "depth_maps/" + stem + ".pfm");
    const std::string conf_path = JoinPath(ws, "confidence_maps/" + stem + ".pfm");
    if (!FileExists(cam_path) || !FileExists(depth_path) || !FileExists(conf_path)) continue;
    const io::MvsnetCamera cam = io::ReadMvsnetCamera(cam_path);
    const cv::Mat depth = io::ReadPfm(depth_path);
    const cv::Mat conf = io::ReadPfm(conf_path);
    if (depth.type() != CV_32FC1 || conf.type() != CV_32FC1 || depth.size() != conf.size()) {
      THROW_DATA_ERROR(conf_path) << "confidence map does not match " << depth_path;
    }
    ++used;
    const Eigen::Matrix3f R = cam.extrinsic.topLeftCorner<3, 3>().cast<float>();
    const Eigen::Vector3f t = cam.extrinsic.topRightCorner<3, 1>().cast<float>();
    const Eigen::Matrix3f K = cam.intrinsic.cast<float>();
    for (size_t i = 0; i < cloud.size(); ++i) {
      const Eigen::Vector3f p = R * cloud.points[i] + t;
      if (!(p.z() > 0)) continue;
      const float u = K(0, 0) * p.x() / p.z() + K(0, 1) * p.y() / p.z() + K(0, 2);
      const float v = K(1, 1) * p.y() / p.z() + K(1, 2);
      // COLMAP's pixel convention (pixel (x, y) covers [x, x + 1) x [y, y + 1)), as the pipeline's K.
      const int x = static_cast<int>(std::floor(u)), y = static_cast<int>(std::floor(v));
      if (x < 0 || y < 0 || x >= depth.cols || y >= depth.rows) continue;
      const float d = depth.at<float>(y, x);
      if (!(d > 0) || std::abs(d - p.z()) > tolerance * d) continue;
      const float c = conf.at<float>(y, x);
      if (!std::isfinite(c)) continue;
      sum[i] += std::clamp(c, 0.0f, 1.0f);
      if (count[i] < 65535) ++count[i];
    }
  }
  out->assign(cloud.size(), std::numeric_limits<float>::quiet_NaN());
  for (size_t i = 0; i < cloud.size(); ++i) {
    if (count[i] > 0) (*out)[i] = sum[i] / count[i];
  }
  return used;
}

// Writes a packed cloud as report/<file> and returns its metadata for data.js.
json WriteCloud(const std::string& ws, const std::string& name, const std::string& file, const ReportCloud& cloud,
                std::set<std::string>* written) {
  json meta;
  const std::vector<uint8_t> bytes = PackCloud(cloud, &meta);
  const uint64_t size = WriteBlobScript(JoinPath(ws, file), name, bytes);
  written->insert(file);
  meta["name"] = name;
  meta["blob"] = name;
  meta["file"] = file;
  meta["bytes"] = size;
  return meta;
}

// Robust centre and radius of a cloud: the 2nd-98th percentile box of each axis.
void RobustBox(const std::vector<Eigen::Vector3f>& points, Eigen::Vector3d* center, double* radius) {
  Eigen::Vector3d lo, hi;
  for (int a = 0; a < 3; ++a) {
    std::vector<float> v;
    v.reserve(points.size());
    for (const auto& p : points) v.push_back(p[a]);
    const size_t i_lo = v.size() / 50, i_hi = v.size() - 1 - v.size() / 50;
    std::nth_element(v.begin(), v.begin() + i_lo, v.end());
    lo[a] = v[i_lo];
    std::nth_element(v.begin(), v.begin() + i_hi, v.end());
    hi[a] = v[i_hi];
  }
  *center = (lo + hi) / 2;
  *radius = std::max((hi - lo).norm() / 2, 1e-6);
}

}  // namespace

bool WorkspaceReportOptions::Check() const {
  return !workspace.empty() && max_cloud_points > 0 && max_error_points > 0 && max_sparse_points > 0 &&
         thumbnail_size >= 16 && thumbnail_size <= 4096 && confidence_depth_tolerance > 0;
}

uint64_t MaxReportBytes(const WorkspaceReportOptions& o, size_t num_views) {
  // Base64 of the packed clouds (10 bytes per point with a scalar, 9 without), the mesh as binary
  // PLY (float x y z + uchar rgb per vertex, uchar count + 3 int per face, vertices <= triangles),
  // the thumbnails, the scripts (three.js r111 ~ 660 kB) and the HTML.
  const auto b64 = [](uint64_t bytes) { return (bytes + 2) / 3 * 4 + 128; };
  uint64_t total = b64(o.max_cloud_points * 10) + b64(o.max_error_points * 9) + b64(o.max_sparse_points * 9);
  total += b64(o.max_mesh_triangles * (15 + 13) + 512);
  total += num_views * (3 * 16000 + 2000);
  total += 1000000 + 256000;
  return total;
}

void RecordRunTimes(const std::string& workspace, const std::vector<std::pair<std::string, double>>& stages) {
  const std::string path = JoinPath(JoinPath(workspace, "logs"), "run_times.json");
  json doc;
  if (FileExists(path)) {
    try {
      doc = ReadJsonFile(path);
    } catch (const DataError& e) {
      LOG_WARNING << "replacing " << path << ": " << e.what();
    }
  }
  if (!doc.is_object()) doc = json::object();
  if (!doc.contains("stages") || !doc["stages"].is_array()) doc["stages"] = json::array();
  for (const auto& [name, seconds] : stages) {
    bool found = false;
    for (json& s : doc["stages"]) {
      if (s.is_object() && Str(s, "name") == name) {
        s["seconds"] = seconds;
        found = true;
      }
    }
    if (!found) doc["stages"].push_back({{"name", name}, {"seconds", seconds}});
  }
  doc["updated"] = internal::NowText();
  CreateDirs(JoinPath(workspace, "logs"));
  WriteFileAtomically(path, [&](std::ostream& out) { out << doc.dump(2) << "\n"; }, false);
}

namespace {

// The workspace's model, summaries and alignment; what is missing becomes a note.
WorkspaceInputs ReadInputs(const WorkspaceReportOptions& options, std::vector<std::string>* notes) {
  WorkspaceInputs in;
  const std::string& ws = options.workspace;
  in.workspace = ws;
  for (const std::string& d : {JoinPath(ws, "sparse"), JoinPath(ws, "sparse/0")}) {
    if (FileExists(JoinPath(d, "cameras.bin")) || FileExists(JoinPath(d, "cameras.txt"))) {
      in.model_dir = d;
      break;
    }
  }
  if (!in.model_dir.empty()) {
    in.model = io::ReadSparseModel(in.model_dir);
    in.has_model = true;
  } else {
    notes->push_back("no COLMAP model in " + JoinPath(ws, "sparse"));
  }
  in.depth_summary = OptionalJson(ws, "depth_summary.json");
  in.fusion_summary = OptionalJson(ws, "fusion_summary.json");
  in.run_times = OptionalJson(ws, "logs/run_times.json");
  in.model_choice = OptionalJson(ws, "logs/colmap_models.json");
  in.aligned_dir = options.aligned_dir;
  if (in.aligned_dir.empty() && DirExists(JoinPath(ws, "aligned"))) in.aligned_dir = JoinPath(ws, "aligned");
  if (!in.aligned_dir.empty() && !DirExists(in.aligned_dir)) {
    throw Error("aligned folder " + in.aligned_dir + " does not exist");
  }
  if (!in.aligned_dir.empty()) {
    in.alignment = OptionalJson(in.aligned_dir, "alignment.json");
    in.cloud_eval = OptionalJson(in.aligned_dir, "cloud_eval.json");
  }
  return in;
}

// Registered images in the model's name order, then views only the depth summary knows; each with
// its depth and fusion summary entries.
std::vector<WorkspaceView> CollectViews(const WorkspaceInputs& in) {
  std::vector<WorkspaceView> views;
  std::map<std::string, size_t> index;  // name -> entry
  const auto add = [&](const std::string& name, const io::Image* image) {
    index[name] = views.size();
    WorkspaceView& view = views.emplace_back();
    view.name = name;
    view.image = image;
  };
  if (in.has_model) {
    std::vector<const io::Image*> images;
    for (const auto& [id, image] : in.model.images) images.push_back(&image);
    std::sort(images.begin(), images.end(), [](const io::Image* a, const io::Image* b) { return a->name < b->name; });
    for (const io::Image* image : images) add(image->name, image);
  }
  const json& depth = in.depth_summary;
  if (depth.is_object() && depth.contains("views") && depth["views"].is_array()) {
    for (const json& v : depth["views"]) {
      const std::string name = Str(v, "name");
      if (name.empty()) continue;
      if (!index.count(name)) add(name, nullptr);
      views[index.at(name)].depth = v;
    }
  }
  const json& fusion = in.fusion_summary;
  if (fusion.is_object() && fusion.contains("views") && fusion["views"].is_array()) {
    for (const json& v : fusion["views"]) {
      const auto it = index.find(Str(v, "name"));
      if (it != index.end()) views[it->second].fusion = v;
    }
  }
  return views;
}

// The bounds the viewer opens on (set by the first cloud written) and the files written so far.
struct SceneWriter {
  const WorkspaceReportOptions& options;
  WorkspaceScene* scene;
  ReportResult* result;
  std::set<std::string>* written;
  Eigen::Vector3d center = Eigen::Vector3d::Zero();
  double radius = 0;

  void AddCloud(const std::string& name, const std::string& file, const ReportCloud& cloud) {
    scene->clouds[name] = WriteCloud(options.workspace, name, file, cloud, written);
    scene->scripts.push_back(file);
  }
  void FitBounds(const ReportCloud& cloud) {
    if (radius == 0) RobustBox(cloud.points, &center, &radius);
  }
};

// fused.ply, thinned to the budget, coloured by confidence where the depth maps allow.
void AddFusedCloud(const std::vector<WorkspaceView>& views, SceneWriter* w) {
  const WorkspaceReportOptions& options = w->options;
  std::vector<std::string>& notes = w->result->notes;
  const std::string fused_path = JoinPath(options.workspace, "fused.ply");
  if (!FileExists(fused_path)) {
    notes.push_back("no fused cloud (" + fused_path + ")");
    return;
  }
  const io::PointCloud fused = io::ReadPointCloudPly(fused_path);
  ReportCloud thin = ThinToBudget(fused.points, fused.colors, {}, options.max_cloud_points);
  w->result->cloud_input_points = fused.size();
  w->result->cloud_points = thin.size();
  if (options.confidence_colors && thin.size() > 0) {
    std::vector<float> confidence;
    const int used = PointConfidences(options.workspace, views, thin, options.confidence_depth_tolerance, &confidence);
    if (used > 0) {
      thin.scalars = std::move(confidence);
      w->scene->has_confidence = true;
    } else {
      notes.push_back("no confidence colours: no view has cams/, depth_maps/ and confidence_maps/ files");
    }
  }
  if (thin.size() > 0) {
    w->FitBounds(thin);
    w->AddCloud("fused", "report/cloud.js", thin);
  }
  json& legends = w->scene->scene["legends"];
  legends["rgb"] = "Colours of the fused points (fused.ply).";
  legends["confidence"] = "Mean IGEV-MVS confidence of the depth maps that see the point within " +
                          Fixed(100 * options.confidence_depth_tolerance, 0) +
                          "% of their depth: turbo colours, blue 0 to red 1; grey where none does.";
}

// The error cloud of igev_eval_cloud. It lives in the reference frame of the alignment: it is
// brought back with the inverse.
void AddErrorCloud(const WorkspaceInputs& in, SceneWriter* w) {
  const std::string error_path = in.aligned_dir.empty() ? "" : JoinPath(in.aligned_dir, "pred_error.ply");
  if (error_path.empty() || !FileExists(error_path)) return;
  const json& alignment = in.alignment;
  const json& m = alignment.is_object() && alignment.contains("transform") ? alignment["transform"]["matrix"] : json();
  if (!m.is_array() || m.size() < 3) {
    w->result->notes.push_back("no error colours: " + error_path + " exists but alignment.json has no transform");
    return;
  }
  Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 4; ++c) T(r, c) = m.at(r).at(c).get<double>();
  }
  const Eigen::Matrix4d inv = T.inverse();
  io::PointCloud error_cloud = io::ReadPointCloudPly(error_path);
  for (auto& p : error_cloud.points) p = (inv.topLeftCorner<3, 3>() * p.cast<double>() + inv.topRightCorner<3, 1>()).cast<float>();
  const ReportCloud thin = ThinToBudget(error_cloud.points, error_cloud.colors, {}, w->options.max_error_points);
  if (thin.size() > 0) {
    w->AddCloud("error", "report/error.js", thin);
    w->scene->has_error = true;
    w->FitBounds(thin);
  }
  double saturation = 0;
  if (in.cloud_eval.is_object() && in.cloud_eval.contains("thresholds") && in.cloud_eval["thresholds"].is_array()) {
    for (const json& t : in.cloud_eval["thresholds"]) saturation = std::max(saturation, Num(t, "threshold"));
  }
  const std::string error_saturation = saturation > 0 ? Fixed(saturation, 4) : "the largest threshold";
  w->scene->scene["legends"]["error"] = "Distance of each point to the ground-truth surface (" + error_path +
                                        ", igev_eval_cloud): white 0 to red at " + error_saturation +
                                        " and beyond; in the workspace frame through the inverse of the alignment.";
}

// A camera's frustum corners `depth` in front of it, in world coordinates.
json FrustumCorners(const io::Image& image, const io::Camera& cam, double depth) {
  const Eigen::Matrix3d R = image.R();
  const Eigen::Vector3d C = image.ProjectionCenter();
  const Eigen::Matrix3d Kinv = cam.K().inverse();
  const double w = static_cast<double>(cam.width), h = static_cast<double>(cam.height);
  json corners = json::array();
  for (const Eigen::Vector2d& px : {Eigen::Vector2d(0, 0), Eigen::Vector2d(w, 0), Eigen::Vector2d(w, h),
                                    Eigen::Vector2d(0, h)}) {
    Eigen::Vector3d ray = Kinv * Eigen::Vector3d(px.x(), px.y(), 1.0);
    ray *= depth / ray.z();
    corners.push_back(Vec(R.transpose() * ray + C));
  }
  return corners;
}

// COLMAP's sparse points and the cameras as frusta; the up direction and the opening view.
void AddModel(const WorkspaceInputs& in, std::vector<WorkspaceView>* views, SceneWriter* w) {
  if (!in.has_model) return;
  const io::SparseModel& model = in.model;
  std::vector<Eigen::Vector3f> points;
  std::vector<std::array<uint8_t, 3>> colors;
  for (const auto& [id, p] : model.points3D) {
    points.push_back(p.xyz.cast<float>());
    colors.push_back({p.rgb[0], p.rgb[1], p.rgb[2]});
  }
  if (!points.empty()) {
    const ReportCloud thin = ThinToBudget(points, colors, {}, w->options.max_sparse_points);
    w->FitBounds(thin);
    w->AddCloud("sparse", "report/sparse.js", thin);
  }
  std::vector<Eigen::Vector3d> centres;
  for (const WorkspaceView& v : *views) {
    if (v.image) centres.push_back(v.image->ProjectionCenter());
  }
  if (w->radius == 0 && !centres.empty()) {
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    for (const auto& c : centres) mean += c;
    w->center = mean / centres.size();
    for (const auto& c : centres) w->radius = std::max(w->radius, (c - w->center).norm());
    w->radius = std::max(w->radius, 1e-3);
  }
  // Frusta one tenth of the median camera distance from the scene deep.
  std::vector<double> distances;
  for (const auto& c : centres) distances.push_back((c - w->center).norm());
  std::sort(distances.begin(), distances.end());
  const double frustum =
      distances.empty() ? w->radius * 0.1 : std::max(distances[distances.size() / 2] * 0.1, 1e-6);
  Eigen::Vector3d up = Eigen::Vector3d::Zero();
  std::vector<json>& cameras = w->scene->cameras;
  for (size_t i = 0; i < views->size(); ++i) {
    WorkspaceView& v = (*views)[i];
    if (!v.image) continue;
    const auto cam_it = model.cameras.find(v.image->camera_id);
    if (cam_it == model.cameras.end()) continue;
    up -= v.image->R().transpose().col(1);  // the camera's y axis points down in the image
    const std::string image_file = JoinPath(in.workspace, "images/" + v.name);
    v.camera = static_cast<int>(cameras.size());
    cameras.push_back({{"name", v.name},
                       {"center", Vec(v.image->ProjectionCenter())},
                       {"corners", FrustumCorners(*v.image, cam_it->second, frustum)},
                       {"image", FileExists(image_file) ? UrlPath("images/" + v.name) : ""},
                       {"view", i}});
  }
  json& scene = w->scene->scene;
  if (up.norm() > 0) scene["up"] = Vec(up.normalized());
  if (!cameras.empty()) {
    // The first view, from a little above and behind its camera: the page opens looking as the
    // first photograph does.
    const Eigen::Vector3d c0 =
        (*views)[0].image ? (*views)[0].image->ProjectionCenter() : w->center + Eigen::Vector3d(1, 1, 1);
    Eigen::Vector3d dir = c0 - w->center;
    if (dir.norm() == 0) dir = Eigen::Vector3d(1, 1, 1);
    dir.normalize();
    if (up.norm() > 0) dir = (dir + 0.35 * up.normalized()).normalized();
    scene["view_direction"] = Vec(dir);
  }
}

// The mesh, for loading on request (as binary PLY, parsed by three.js' PLYLoader).
void AddMesh(SceneWriter* w, std::set<std::string>* on_request) {
  const WorkspaceReportOptions& options = w->options;
  const std::string mesh_path = JoinPath(options.workspace, "meshed-poisson.ply");
  if (!FileExists(mesh_path)) return;
  io::TriangleMesh mesh = io::ReadTriangleMeshPly(mesh_path);
  if (mesh.triangles.size() > options.max_mesh_triangles || mesh.vertices.size() > options.max_mesh_triangles) {
    w->result->notes.push_back("mesh not embedded: " + mesh_path + " has " + FormatCount(mesh.triangles.size()) +
                               " triangles, more than the budget of " + FormatCount(options.max_mesh_triangles) +
                               " (open it in MeshLab)");
    return;
  }
  if (mesh.triangles.empty()) return;
  mesh.vertex_normals.clear();  // the page recomputes them: 12 bytes a vertex saved
  std::ostringstream ply;
  io::WriteTriangleMeshPly(ply, mesh, /*binary=*/true);
  const std::string text = ply.str();
  const uint64_t size = WriteBlobScript(JoinPath(options.workspace, "report/mesh.js"), "mesh",
                                        std::vector<uint8_t>(text.begin(), text.end()));
  w->written->insert("report/mesh.js");
  on_request->insert("report/mesh.js");
  w->scene->mesh = {{"blob", "mesh"}, {"file", "report/mesh.js"}, {"bytes", size},
                    {"triangles", mesh.triangles.size()}, {"vertices", mesh.vertices.size()}};
  w->scene->scene["mesh"] = w->scene->mesh;
}

// The gallery's thumbnails of each view's image, depth and confidence preview.
void WriteThumbnails(const WorkspaceReportOptions& options, std::vector<WorkspaceView>* views,
                     std::set<std::string>* written, std::vector<std::string>* notes) {
  const std::string& ws = options.workspace;
  const std::string thumbs = "report/thumbs/s" + std::to_string(options.thumbnail_size) + "/";
  for (WorkspaceView& view : *views) {
    const std::string stem = ViewStem(view.name);
    const std::tuple<std::string, const char*, std::string*> kinds[] = {
        {JoinPath(ws, "images/" + view.name), "_image.jpg", &view.image_thumb},
        {JoinPath(ws, "previews/" + stem + "_depth.png"), "_depth.jpg", &view.depth_thumb},
        {JoinPath(ws, "previews/" + stem + "_confidence.png"), "_confidence.jpg", &view.confidence_thumb}};
    for (const auto& [source, suffix, thumb] : kinds) {
      const std::string relative = thumbs + stem + suffix;
      if (FileExists(source) && Thumbnail(source, ws, relative, options.thumbnail_size, written, notes)) {
        *thumb = relative;
      }
    }
  }
}

}  // namespace

ReportResult WriteWorkspaceReport(const WorkspaceReportOptions& options) {
  THROW_CHECK(options.Check()) << "invalid report options";
  const std::string& ws = options.workspace;
  if (!DirExists(ws)) throw Error("workspace " + ws + " does not exist");
  ReportResult result;
  std::set<std::string> written, on_request;
  const auto timer_start = std::chrono::steady_clock::now();

  const WorkspaceInputs in = ReadInputs(options, &result.notes);
  std::vector<WorkspaceView> views = CollectViews(in);
  result.num_views = views.size();

  // The 3-D scene: assets, clouds, cameras, mesh.
  result.has_viewer = WriteAssets(ws, /*with_viewer=*/true, options.three_js_dir, &written);
  if (!result.has_viewer) {
    result.notes.push_back("no 3-D view: three.js not found in " + ThreeJsDir(options.three_js_dir) +
                           " (Debian package libjs-three)");
  }
  WorkspaceScene scene;
  scene.scene["viewer_expected"] = result.has_viewer;
  scene.scene["legends"] = json::object();
  if (result.has_viewer) scene.scripts = ViewerScripts();
  scene.scripts.push_back("report/data.js");
  SceneWriter writer{options, &scene, &result, &written};
  AddFusedCloud(views, &writer);
  AddErrorCloud(in, &writer);
  AddModel(in, &views, &writer);
  scene.scene["center"] = Vec(writer.center);
  scene.scene["radius"] = writer.radius;
  scene.scene["cameras"] = scene.cameras;
  scene.scene["clouds"] = scene.clouds;
  AddMesh(&writer, &on_request);
  WriteThumbnails(options, &views, &written, &result.notes);

  const json data = {{"kind", "workspace"}, {"scene", scene.scene}};
  internal::WriteText(ws, "report/data.js", "window.IGEV_REPORT = " + data.dump() + ";\n", &written);

  const std::string body = internal::WorkspacePageBody(options, in, views, scene, result);
  const std::string budget = "Budgets: fused cloud " + FormatCount(options.max_cloud_points) + " points, error cloud " +
                             FormatCount(options.max_error_points) + ", sparse " + FormatCount(options.max_sparse_points) +
                             ", mesh " + FormatCount(options.max_mesh_triangles) +
                             " triangles; at most " + FormatBytes(MaxReportBytes(options, views.size())) +
                             " for this many views.";
  internal::FinishPage(ws, body, PageTail(scene.scripts), budget, on_request, &written, &result);
  result.bound_bytes = MaxReportBytes(options, views.size());
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - timer_start).count();
  LOG_INFO << "report: " << views.size() << " views, " << result.cloud_points << " of " << result.cloud_input_points
           << " fused points shown, " << FormatBytes(result.total_bytes) << " in " << FormatSeconds(seconds);
  for (const std::string& n : result.notes) LOG_INFO << "report: " << n;
  return result;
}

}  // namespace igev::report
