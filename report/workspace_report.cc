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
#include <ctime>
#include <filesystem>
#include <fstream>
#include <map>
#include <regex>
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

namespace igev::report {
namespace fs = std::filesystem;
using internal::Num;
using internal::ReadJsonFile;
using internal::Str;
using mvs::ViewStem;  // the output file stem of a view, as igev_mvs depth names its maps
using nlohmann::json;

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

json Vec(const Eigen::Vector3d& v) { return json::array({v.x(), v.y(), v.z()}); }

// One gallery entry: a registered image and/or a view of depth_summary.json.
struct View {
  std::string name;
  const io::Image* image = nullptr;  // in the model, when registered
  json depth;                        // its depth_summary.json entry (or null)
  json fusion;                       // its fusion_summary.json entry (or null)
  int camera = -1;                   // index into the viewer's cameras
};

// The time COLMAP printed at the end of a step ("Elapsed time: 1.234 [minutes]" or "[seconds]"),
// the last such line of its log; NaN if none.
double ColmapLogSeconds(const std::string& path) {
  std::ifstream in(path);
  static const std::regex pattern(R"(Elapsed time:\s*([0-9.]+)\s*\[(minutes|seconds)\])");
  std::string line;
  double seconds = kNaN;
  std::smatch m;
  while (std::getline(in, line)) {
    if (std::regex_search(line, m, pattern)) {
      seconds = std::stod(m[1].str()) * (m[2].str() == "minutes" ? 60.0 : 1.0);
    }
  }
  return seconds;
}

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
int PointConfidences(const std::string& ws, const std::vector<View>& views, const ReportCloud& cloud, double tolerance,
                     std::vector<float>* out) {
  std::vector<float> sum(cloud.size(), 0.0f);
  std::vector<uint16_t> count(cloud.size(), 0);
  int used = 0;
  for (const View& view : views) {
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

std::string Percent(double fraction, int decimals = 1) {
  return std::isfinite(fraction) ? Fixed(100 * fraction, decimals) + "%" : "-";
}

std::string NowText() {
  const std::time_t now = std::time(nullptr);
  char buf[64];
  std::strftime(buf, sizeof(buf), "%Y-%m-%d %H:%M", std::localtime(&now));
  return buf;
}

std::string Li(const std::string& key, const std::string& value) {
  return "<li>" + HtmlEscape(key) + ": " + HtmlEscape(value) + "</li>";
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
  doc["updated"] = NowText();
  CreateDirs(JoinPath(workspace, "logs"));
  WriteFileAtomically(path, [&](std::ostream& out) { out << doc.dump(2) << "\n"; }, false);
}

ReportResult WriteWorkspaceReport(const WorkspaceReportOptions& options) {
  THROW_CHECK(options.Check()) << "invalid report options";
  const std::string& ws = options.workspace;
  if (!DirExists(ws)) throw Error("workspace " + ws + " does not exist");
  ReportResult result;
  std::vector<std::string>& notes = result.notes;
  std::set<std::string> written, on_request;
  const auto timer_start = std::chrono::steady_clock::now();

  // ---- inputs
  io::SparseModel model;
  bool has_model = false;
  std::string model_dir;
  for (const std::string& d : {JoinPath(ws, "sparse"), JoinPath(ws, "sparse/0")}) {
    if (FileExists(JoinPath(d, "cameras.bin")) || FileExists(JoinPath(d, "cameras.txt"))) {
      model_dir = d;
      break;
    }
  }
  if (!model_dir.empty()) {
    model = io::ReadSparseModel(model_dir);
    has_model = true;
  } else {
    notes.push_back("no COLMAP model in " + JoinPath(ws, "sparse"));
  }
  const json depth_summary = OptionalJson(ws, "depth_summary.json");
  const json fusion_summary = OptionalJson(ws, "fusion_summary.json");
  const json run_times = OptionalJson(ws, "logs/run_times.json");
  const json model_choice = OptionalJson(ws, "logs/colmap_models.json");
  std::string aligned = options.aligned_dir;
  if (aligned.empty() && DirExists(JoinPath(ws, "aligned"))) aligned = JoinPath(ws, "aligned");
  if (!aligned.empty() && !DirExists(aligned)) throw Error("aligned folder " + aligned + " does not exist");
  const json alignment = aligned.empty() ? json() : OptionalJson(aligned, "alignment.json");
  const json cloud_eval = aligned.empty() ? json() : OptionalJson(aligned, "cloud_eval.json");

  // ---- views: registered images in the model's order, then views only the depth summary knows
  std::vector<View> views;
  std::map<std::string, size_t> view_index;
  if (has_model) {
    std::vector<const io::Image*> images;
    for (const auto& [id, image] : model.images) images.push_back(&image);
    std::sort(images.begin(), images.end(), [](const io::Image* a, const io::Image* b) { return a->name < b->name; });
    for (const io::Image* image : images) {
      view_index[image->name] = views.size();
      views.push_back({image->name, image, json(), json(), -1});
    }
  }
  if (depth_summary.is_object() && depth_summary.contains("views") && depth_summary["views"].is_array()) {
    for (const json& v : depth_summary["views"]) {
      const std::string name = Str(v, "name");
      if (name.empty()) continue;
      if (!view_index.count(name)) {
        view_index[name] = views.size();
        views.push_back({name, nullptr, json(), json(), -1});
      }
      views[view_index[name]].depth = v;
    }
  }
  if (fusion_summary.is_object() && fusion_summary.contains("views") && fusion_summary["views"].is_array()) {
    for (const json& v : fusion_summary["views"]) {
      const auto it = view_index.find(Str(v, "name"));
      if (it != view_index.end()) views[it->second].fusion = v;
    }
  }
  result.num_views = views.size();

  // ---- assets and the 3-D scene
  result.has_viewer = WriteAssets(ws, /*with_viewer=*/true, options.three_js_dir, &written);
  if (!result.has_viewer) notes.push_back("no 3-D view: three.js not found in " + ThreeJsDir(options.three_js_dir) +
                                          " (Debian package libjs-three)");
  json scene = json::object();
  scene["viewer_expected"] = result.has_viewer;
  json clouds = json::object();
  json legends = json::object();
  std::vector<std::string> scripts = result.has_viewer ? ViewerScripts() : std::vector<std::string>();
  scripts.push_back("report/data.js");
  Eigen::Vector3d center = Eigen::Vector3d::Zero();
  double radius = 0;
  bool has_confidence = false, has_error = false;
  std::string error_saturation;

  const std::string fused_path = JoinPath(ws, "fused.ply");
  if (FileExists(fused_path)) {
    const io::PointCloud fused = io::ReadPointCloudPly(fused_path);
    ReportCloud thin = ThinToBudget(fused.points, fused.colors, {}, options.max_cloud_points);
    result.cloud_input_points = fused.size();
    result.cloud_points = thin.size();
    if (options.confidence_colors && thin.size() > 0) {
      std::vector<float> confidence;
      const int used = PointConfidences(ws, views, thin, options.confidence_depth_tolerance, &confidence);
      if (used > 0) {
        thin.scalars = std::move(confidence);
        has_confidence = true;
      } else {
        notes.push_back("no confidence colours: no view has cams/, depth_maps/ and confidence_maps/ files");
      }
    }
    if (thin.size() > 0) {
      RobustBox(thin.points, &center, &radius);
      clouds["fused"] = WriteCloud(ws, "fused", "report/cloud.js", thin, &written);
      scripts.push_back("report/cloud.js");
    }
    legends["rgb"] = "Colours of the fused points (fused.ply).";
    legends["confidence"] = "Mean IGEV-MVS confidence of the depth maps that see the point within " +
                            Fixed(100 * options.confidence_depth_tolerance, 0) +
                            "% of their depth: turbo colours, blue 0 to red 1; grey where none does.";
  } else {
    notes.push_back("no fused cloud (" + fused_path + ")");
  }

  // The error cloud lives in the reference frame of the alignment: bring it back with the inverse.
  const std::string error_path = aligned.empty() ? "" : JoinPath(aligned, "pred_error.ply");
  if (!error_path.empty() && FileExists(error_path)) {
    const json& m = alignment.is_object() && alignment.contains("transform") ? alignment["transform"]["matrix"] : json();
    if (m.is_array() && m.size() >= 3) {
      Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
      for (int r = 0; r < 3; ++r) {
        for (int c = 0; c < 4; ++c) T(r, c) = m.at(r).at(c).get<double>();
      }
      const Eigen::Matrix4d inv = T.inverse();
      io::PointCloud error_cloud = io::ReadPointCloudPly(error_path);
      for (auto& p : error_cloud.points) p = (inv.topLeftCorner<3, 3>() * p.cast<double>() + inv.topRightCorner<3, 1>()).cast<float>();
      const ReportCloud thin = ThinToBudget(error_cloud.points, error_cloud.colors, {}, options.max_error_points);
      if (thin.size() > 0) {
        clouds["error"] = WriteCloud(ws, "error", "report/error.js", thin, &written);
        scripts.push_back("report/error.js");
        has_error = true;
        if (radius == 0) RobustBox(thin.points, &center, &radius);
      }
      double saturation = 0;
      if (cloud_eval.is_object() && cloud_eval.contains("thresholds") && cloud_eval["thresholds"].is_array()) {
        for (const json& t : cloud_eval["thresholds"]) saturation = std::max(saturation, Num(t, "threshold"));
      }
      error_saturation = saturation > 0 ? Fixed(saturation, 4) : "the largest threshold";
      legends["error"] = "Distance of each point to the ground-truth surface (" + error_path +
                         ", igev_eval_cloud): white 0 to red at " + error_saturation +
                         " and beyond; in the workspace frame through the inverse of the alignment.";
    } else {
      notes.push_back("no error colours: " + error_path + " exists but alignment.json has no transform");
    }
  }

  // Sparse points and cameras.
  std::vector<json> cameras;
  double reprojection_sum = 0, track_sum = 0;
  if (has_model) {
    std::vector<Eigen::Vector3f> points;
    std::vector<std::array<uint8_t, 3>> colors;
    for (const auto& [id, p] : model.points3D) {
      points.push_back(p.xyz.cast<float>());
      colors.push_back({p.rgb[0], p.rgb[1], p.rgb[2]});
      reprojection_sum += p.error;
      track_sum += p.track.size();
    }
    if (!points.empty()) {
      const ReportCloud thin = ThinToBudget(points, colors, {}, options.max_sparse_points);
      if (radius == 0) RobustBox(thin.points, &center, &radius);
      clouds["sparse"] = WriteCloud(ws, "sparse", "report/sparse.js", thin, &written);
      scripts.push_back("report/sparse.js");
    }
    std::vector<Eigen::Vector3d> centres;
    for (const View& v : views) {
      if (v.image) centres.push_back(v.image->ProjectionCenter());
    }
    if (radius == 0 && !centres.empty()) {
      Eigen::Vector3d mean = Eigen::Vector3d::Zero();
      for (const auto& c : centres) mean += c;
      center = mean / centres.size();
      for (const auto& c : centres) radius = std::max(radius, (c - center).norm());
      radius = std::max(radius, 1e-3);
    }
    // Frusta one tenth of the median camera distance from the scene deep.
    std::vector<double> distances;
    for (const auto& c : centres) distances.push_back((c - center).norm());
    std::sort(distances.begin(), distances.end());
    const double frustum = distances.empty() ? radius * 0.1 : std::max(distances[distances.size() / 2] * 0.1, 1e-6);
    Eigen::Vector3d up = Eigen::Vector3d::Zero();
    for (View& v : views) {
      if (!v.image) continue;
      const auto cam_it = model.cameras.find(v.image->camera_id);
      if (cam_it == model.cameras.end()) continue;
      const io::Camera& cam = cam_it->second;
      const Eigen::Matrix3d R = v.image->R();
      const Eigen::Vector3d C = v.image->ProjectionCenter();
      const Eigen::Matrix3d Kinv = cam.K().inverse();
      const double w = static_cast<double>(cam.width), h = static_cast<double>(cam.height);
      json corners = json::array();
      for (const Eigen::Vector2d& px : {Eigen::Vector2d(0, 0), Eigen::Vector2d(w, 0), Eigen::Vector2d(w, h),
                                        Eigen::Vector2d(0, h)}) {
        Eigen::Vector3d ray = Kinv * Eigen::Vector3d(px.x(), px.y(), 1.0);
        ray *= frustum / ray.z();
        corners.push_back(Vec(R.transpose() * ray + C));
      }
      up -= R.transpose().col(1);  // the camera's y axis points down in the image
      const std::string image_file = JoinPath(ws, "images/" + v.name);
      v.camera = static_cast<int>(cameras.size());
      cameras.push_back({{"name", v.name},
                         {"center", Vec(C)},
                         {"corners", corners},
                         {"image", FileExists(image_file) ? UrlPath("images/" + v.name) : ""},
                         {"view", view_index[v.name]}});
    }
    if (up.norm() > 0) scene["up"] = Vec(up.normalized());
    if (!cameras.empty()) {
      // The first view, from a little above and behind its camera: the page opens looking as the
      // first photograph does.
      const Eigen::Vector3d c0 = views[0].image ? views[0].image->ProjectionCenter() : center + Eigen::Vector3d(1, 1, 1);
      Eigen::Vector3d dir = c0 - center;
      if (dir.norm() == 0) dir = Eigen::Vector3d(1, 1, 1);
      dir.normalize();
      if (up.norm() > 0) dir = (dir + 0.35 * up.normalized()).normalized();
      scene["view_direction"] = Vec(dir);
    }
  }
  scene["center"] = Vec(center);
  scene["radius"] = radius;
  scene["cameras"] = cameras;
  scene["clouds"] = clouds;
  scene["legends"] = legends;

  // The mesh, for loading on request (as binary PLY, parsed by three.js' PLYLoader).
  const std::string mesh_path = JoinPath(ws, "meshed-poisson.ply");
  json mesh_meta;
  if (FileExists(mesh_path)) {
    io::TriangleMesh mesh = io::ReadTriangleMeshPly(mesh_path);
    if (mesh.triangles.size() > options.max_mesh_triangles || mesh.vertices.size() > options.max_mesh_triangles) {
      notes.push_back("mesh not embedded: " + mesh_path + " has " + FormatCount(mesh.triangles.size()) +
                      " triangles, more than the budget of " + FormatCount(options.max_mesh_triangles) +
                      " (open it in MeshLab)");
    } else if (!mesh.triangles.empty()) {
      mesh.vertex_normals.clear();  // the page recomputes them: 12 bytes a vertex saved
      std::ostringstream ply;
      io::WriteTriangleMeshPly(ply, mesh, /*binary=*/true);
      const std::string text = ply.str();
      const uint64_t size = WriteBlobScript(JoinPath(ws, "report/mesh.js"), "mesh",
                                            std::vector<uint8_t>(text.begin(), text.end()));
      written.insert("report/mesh.js");
      on_request.insert("report/mesh.js");
      mesh_meta = {{"blob", "mesh"}, {"file", "report/mesh.js"}, {"bytes", size},
                   {"triangles", mesh.triangles.size()}, {"vertices", mesh.vertices.size()}};
      scene["mesh"] = mesh_meta;
    }
  }

  // ---- gallery thumbnails
  const std::string thumbs = "report/thumbs/s" + std::to_string(options.thumbnail_size) + "/";
  struct Thumbs {
    std::string image, depth, confidence;
  };
  std::vector<Thumbs> view_thumbs(views.size());
  for (size_t i = 0; i < views.size(); ++i) {
    const std::string stem = ViewStem(views[i].name);
    const std::pair<std::string, std::string Thumbs::*> kinds[] = {
        {JoinPath(ws, "images/" + views[i].name), &Thumbs::image},
        {JoinPath(ws, "previews/" + stem + "_depth.png"), &Thumbs::depth},
        {JoinPath(ws, "previews/" + stem + "_confidence.png"), &Thumbs::confidence}};
    const char* suffix[] = {"_image.jpg", "_depth.jpg", "_confidence.jpg"};
    for (int k = 0; k < 3; ++k) {
      const std::string relative = thumbs + stem + suffix[k];
      if (FileExists(kinds[k].first) &&
          Thumbnail(kinds[k].first, ws, relative, options.thumbnail_size, &written, &notes)) {
        view_thumbs[i].*(kinds[k].second) = relative;
      }
    }
  }

  // ---- data.js
  const json data = {{"kind", "workspace"}, {"scene", scene}};
  internal::WriteText(ws, "report/data.js", "window.IGEV_REPORT = " + data.dump() + ";\n", &written);

  // ---- the page
  std::ostringstream html;
  const std::string ws_name = fs::path(fs::absolute(ws)).lexically_normal().filename().string();
  html << PageHead("Reconstruction report: " + ws_name);
  std::ostringstream headline;
  if (has_model) {
    headline << model.images.size() << " images registered, " << FormatCount(model.points3D.size()) << " sparse points";
  }
  if (result.cloud_input_points > 0) {
    headline << (headline.tellp() > 0 ? ", " : "") << FormatCount(result.cloud_input_points) << " fused points";
  }
  if (!mesh_meta.is_null()) headline << ", mesh of " << FormatCount(mesh_meta["triangles"].get<size_t>()) << " triangles";
  html << "<header><h1>Reconstruction report: " << HtmlEscape(ws_name) << "</h1><p>" << HtmlEscape(headline.str())
       << " &middot; " << HtmlEscape(fs::absolute(ws).lexically_normal().string()) << " &middot; " << NowText()
       << "</p></header>\n<main>\n";
  if (!notes.empty()) {
    html << "<section><ul class=\"notes\">";
    for (const std::string& n : notes) html << "<li>" << HtmlEscape(n) << "</li>";
    html << "</ul></section>\n";
  }

  // Viewer.
  if (!clouds.empty() || !cameras.empty()) {
    html << "<section id=\"viewer\"><h2>3-D view</h2>\n<div class=\"controls\">";
    if (clouds.contains("fused") || has_error) {
      html << "<label>Cloud colours <select id=\"color-mode\">";
      if (clouds.contains("fused")) html << "<option value=\"rgb\">image colours</option>";
      if (has_confidence) html << "<option value=\"confidence\">confidence</option>";
      if (has_error) html << "<option value=\"error\">error to ground truth</option>";
      html << "</select></label><label><input type=\"checkbox\" id=\"show-cloud\" checked> fused cloud</label>";
    }
    if (clouds.contains("sparse")) {
      html << "<label><input type=\"checkbox\" id=\"show-sparse\"" << (clouds.contains("fused") ? "" : " checked")
           << "> sparse points</label>";
    }
    if (!cameras.empty()) html << "<label><input type=\"checkbox\" id=\"show-cameras\" checked> cameras</label>";
    if (!mesh_meta.is_null()) {
      html << "<label><input type=\"checkbox\" id=\"show-mesh\"> mesh (" << FormatBytes(mesh_meta["bytes"].get<uint64_t>())
           << ", loads on request)</label><span id=\"mesh-status\" class=\"note\"></span>";
    }
    html << "<label>Point size <input type=\"range\" id=\"point-size\" min=\"1\" max=\"8\" step=\"0.5\" value=\"2\"></label>"
         << "<button id=\"reset-view\">Reset view</button></div>\n"
         << "<div class=\"viewer-row\"><div class=\"canvas-box\"></div><div id=\"camera-panel\"><p class=\"note\">"
         << "Drag to rotate, right-drag to pan, scroll to zoom. Click a camera (yellow frustum) to see its image."
         << "</p></div></div>\n<p class=\"note\"><span id=\"color-legend\"></span> ";
    if (clouds.contains("fused")) {
      const json& f = clouds["fused"];
      html << "Fused cloud: " << FormatCount(f["count"].get<size_t>()) << " of " << FormatCount(result.cloud_input_points)
           << " points shown (budget " << FormatCount(options.max_cloud_points) << ", voxel grid";
      if (f["voxel_size"].get<double>() > 0) html << " of " << Fixed(f["voxel_size"].get<double>(), 5);
      html << "). ";
    }
    if (clouds.contains("sparse")) {
      html << "Sparse: " << FormatCount(clouds["sparse"]["count"].get<size_t>()) << " points. ";
    }
    html << "</p></section>\n";
  }

  // Figures.
  html << "<section id=\"figures\"><h2>Run</h2><div class=\"tables\">\n";
  if (has_model) {
    const size_t n = model.points3D.size();
    size_t observations = 0;
    for (const auto& [id, image] : model.images) {
      for (const auto& p : image.points2D) observations += p.point3D_id != io::kInvalidPoint3DId;
    }
    html << "<div><h3>COLMAP model</h3>"
         << KeyValueTable({{"model", model_dir},
                           {"images registered", std::to_string(model.images.size())},
                           {"cameras", std::to_string(model.cameras.size())},
                           {"3-D points", FormatCount(n)},
                           {"observations", FormatCount(observations)},
                           {"mean reprojection error", n ? Fixed(reprojection_sum / n, 3) + " px" : "-"},
                           {"mean track length", n ? Fixed(track_sum / n, 2) : "-"}});
    if (model_choice.is_object() && model_choice.contains("candidates") && model_choice["candidates"].size() > 1) {
      HtmlTable t({"attempt", "model", "images", "points", "reproj. px", ""});
      for (const json& c : model_choice["candidates"]) {
        t.Row().Number(Num(c, "attempt"), 0).Cell(Str(c, "path")).Number(Num(c, "registered_images"), 0)
            .Number(Num(c, "points"), 0).Number(Num(c, "mean_reprojection_error_px"), 3)
            .Cell(Str(c, "path") == Str(model_choice, "chosen") ? "kept" : "");
      }
      html << "<p class=\"note\">Mapper models (" << HtmlEscape(Str(model_choice, "rule")) << "):</p>" << t.Render();
    }
    html << "</div>\n";
  }

  // Stage times.
  {
    HtmlTable t({"stage", "time", "source"});
    if (run_times.is_object() && run_times.contains("stages")) {
      for (const json& s : run_times["stages"]) {
        t.Row().Cell(Str(s, "name")).Raw(HtmlEscape(FormatSeconds(Num(s, "seconds"))), std::to_string(Num(s, "seconds")))
            .Cell("logs/run_times.json (latest igev_mvs run)");
      }
    }
    std::vector<std::string> logs;
    if (DirExists(JoinPath(ws, "logs"))) {
      for (const auto& e : fs::directory_iterator(JoinPath(ws, "logs"))) {
        const std::string name = e.path().filename().string();
        if (name.rfind("colmap_", 0) == 0 && e.path().extension() == ".log") logs.push_back(name);
      }
    }
    std::sort(logs.begin(), logs.end());
    for (const std::string& name : logs) {
      const double seconds = ColmapLogSeconds(JoinPath(ws, "logs/" + name));
      if (!std::isfinite(seconds)) continue;
      t.Row().Cell("COLMAP " + name.substr(7, name.size() - 11)).Raw(HtmlEscape(FormatSeconds(seconds)), std::to_string(seconds))
          .Cell("logs/" + name);
    }
    if (depth_summary.is_object() && depth_summary.contains("views")) {
      double sum = 0;
      int counted = 0;
      for (const json& v : depth_summary["views"]) {
        if (std::isfinite(Num(v, "seconds"))) {
          sum += Num(v, "seconds");
          ++counted;
        }
      }
      t.Row().Cell("depth maps (" + std::to_string(counted) + " views)").Raw(HtmlEscape(FormatSeconds(sum)), std::to_string(sum))
          .Cell("depth_summary.json (sum over views)");
    }
    if (std::isfinite(Num(fusion_summary, "seconds"))) {
      t.Row().Cell("fusion").Raw(HtmlEscape(FormatSeconds(Num(fusion_summary, "seconds"))),
                                std::to_string(Num(fusion_summary, "seconds")))
          .Cell("fusion_summary.json");
    }
    if (t.rows() > 0) html << "<div><h3>Stage times</h3>" << t.Render() << "</div>\n";
  }

  if (depth_summary.is_object()) {
    int done = 0, failed = 0;
    double valid = 0, conf = 0;
    int n = 0;
    for (const json& v : depth_summary.value("views", json::array())) {
      const std::string status = Str(v, "status");
      failed += status.rfind("failed", 0) == 0;
      done += status.rfind("failed", 0) != 0;
      if (std::isfinite(Num(v, "valid_fraction"))) {
        valid += Num(v, "valid_fraction");
        conf += std::isfinite(Num(v, "mean_confidence")) ? Num(v, "mean_confidence") : 0;
        ++n;
      }
    }
    html << "<div><h3>Depth maps</h3>"
         << KeyValueTable({{"weights", Str(depth_summary, "weights")},
                           {"views per call", Fixed(Num(depth_summary, "num_views"), 0)},
                           {"iterations", Fixed(Num(depth_summary, "iterations"), 0)},
                           {"device", Str(depth_summary, "device")},
                           {"views done / failed", std::to_string(done) + " / " + std::to_string(failed)},
                           {"mean valid fraction", n ? Percent(valid / n) : "-"},
                           {"mean confidence", n ? Fixed(conf / n, 3) : "-"}})
         << "</div>\n";
  }

  if (fusion_summary.is_object()) {
    std::vector<std::pair<std::string, std::string>> rows = {
        {"mode", Str(fusion_summary, "mode")},
        {"points", FormatCount(static_cast<uint64_t>(std::max(0.0, Num(fusion_summary, "num_points"))))},
        {"reference views", Fixed(Num(fusion_summary, "num_reference_views"), 0)},
        {"mean kept ratio", Percent(Num(fusion_summary, "mean_kept_ratio"))},
        {"time", FormatSeconds(Num(fusion_summary, "seconds"))}};
    if (std::isfinite(Num(fusion_summary, "log_scale"))) {
      rows.push_back({"threshold scale 10^t, t", Fixed(Num(fusion_summary, "log_scale"), 3)});
    }
    const json& o = fusion_summary.value("options", json::object());
    if (std::isfinite(Num(o, "min_confidence"))) rows.push_back({"min confidence", Fixed(Num(o, "min_confidence"), 2)});
    if (std::isfinite(Num(o, "min_texture"))) rows.push_back({"min texture", Fixed(Num(o, "min_texture"), 2)});
    html << "<div><h3>Fusion</h3>" << KeyValueTable(rows) << "</div>\n";
  }

  if (alignment.is_object()) {
    const json& t = alignment.value("transform", json::object());
    const json& ce = alignment.value("center_error", json::object()).value("all", json::object());
    const json& cr = alignment.value("center_error_relative", json::object());
    const json& ae = alignment.value("angular_error_deg", json::object()).value("all", json::object());
    html << "<div><h3>Alignment to the reference cameras</h3>"
         << KeyValueTable({{"reference", Str(alignment, "reference")},
                           {"cameras matched", Fixed(Num(alignment, "num_matched"), 0)},
                           {"outliers", Fixed(Num(alignment, "num_outliers"), 0)},
                           {"scale", Fixed(Num(t, "scale"), 6)},
                           {"rotation", Fixed(Num(t, "rotation_angle_deg"), 3) + " deg"},
                           {"centre error median / max", Fixed(Num(ce, "median"), 5) + " / " + Fixed(Num(ce, "max"), 5)},
                           {"relative to the scene size", Percent(Num(cr, "median"), 3) + " / " + Percent(Num(cr, "max"), 3)},
                           {"angular error median / max", Fixed(Num(ae, "median"), 3) + " / " + Fixed(Num(ae, "max"), 3) + " deg"}});
    if (alignment.contains("cameras") && alignment["cameras"].is_array()) {
      HtmlTable cams({"camera", "centre error", "relative", "angle deg", "outlier"});
      for (const json& c : alignment["cameras"]) {
        cams.Row().Cell(Str(c, "name")).Number(Num(c, "center_error"), 5).Number(100 * Num(c, "center_error_relative"), 3, "%")
            .Number(Num(c, "angular_error_deg"), 3).Cell(c.value("outlier", false) ? "yes" : "");
      }
      html << "<details><summary>per camera</summary>" << cams.Render() << "</details>";
    }
    html << "</div>\n";
  }

  if (cloud_eval.is_object()) {
    HtmlTable t({"threshold", "precision", "recall", "F-score"});
    for (const json& r : cloud_eval.value("thresholds", json::array())) {
      t.Row().Number(Num(r, "threshold"), 4).Number(100 * Num(r, "precision"), 2, "%").Number(100 * Num(r, "recall"), 2, "%")
          .Number(100 * Num(r, "fscore"), 2, "%");
    }
    html << "<div><h3>Cloud against the ground truth</h3>" << t.Render()
         << KeyValueTable({{"accuracy mean / median", Fixed(Num(cloud_eval, "accuracy_mean"), 5) + " / " +
                                                          Fixed(Num(cloud_eval, "accuracy_median"), 5)},
                           {"completeness mean / median", Fixed(Num(cloud_eval, "completeness_mean"), 5) + " / " +
                                                              Fixed(Num(cloud_eval, "completeness_median"), 5)},
                           {"points used (prediction / truth)", Fixed(Num(cloud_eval, "num_prediction_used"), 0) + " / " +
                                                                    Fixed(Num(cloud_eval, "num_ground_truth_used"), 0)},
                           {"resolution", Fixed(Num(cloud_eval, "resolution"), 4)}})
         << "</div>\n";
  }
  html << "</div></section>\n";

  // Gallery.
  if (!views.empty()) {
    html << "<section id=\"gallery\"><h2>Views (" << views.size() << ")</h2><div class=\"gallery\">\n";
    for (size_t i = 0; i < views.size(); ++i) {
      const View& v = views[i];
      const std::string stem = ViewStem(v.name);
      html << "<div class=\"view-card\" data-view=\"" << i << "\" data-camera=\"" << v.camera << "\"><div class=\"name\"><span>"
           << HtmlEscape(v.name) << "</span>"
           << (v.camera >= 0 && result.has_viewer ? "<button class=\"locate\">show camera</button>" : "") << "</div>";
      html << "<div class=\"thumbs\">";
      const std::pair<std::string, std::string> cells[] = {
          {view_thumbs[i].image, "images/" + v.name},
          {view_thumbs[i].depth, "previews/" + stem + "_depth.png"},
          {view_thumbs[i].confidence, "previews/" + stem + "_confidence.png"}};
      const char* what[] = {"image", "depth", "confidence"};
      for (int k = 0; k < 3; ++k) {
        if (cells[k].first.empty()) {
          html << "<span class=\"missing\">no " << what[k] << "</span>";
        } else {
          html << "<a href=\"" << UrlPath(cells[k].second) << "\" data-check title=\"" << what[k] << " (full size)\"><img src=\""
               << UrlPath(cells[k].first) << "\" alt=\"" << what[k] << " of " << HtmlEscape(v.name) << "\"></a>";
        }
      }
      html << "</div><ul class=\"figures\">";
      if (v.depth.is_object()) {
        const std::string status = Str(v.depth, "status");
        html << "<li" << (status.rfind("failed", 0) == 0 ? " class=\"status-failed\"" : "") << ">status: "
             << HtmlEscape(status) << "</li>"
             << Li("time", FormatSeconds(Num(v.depth, "seconds")))
             << Li("iterations", Fixed(Num(v.depth, "iterations_run"), 0))
             << Li("depth", Fixed(Num(v.depth, "depth_min"), 3) + " - " + Fixed(Num(v.depth, "depth_max"), 3))
             << Li("valid", Percent(Num(v.depth, "valid_fraction")))
             << Li("confidence", Fixed(Num(v.depth, "mean_confidence"), 3))
             << Li("size", Fixed(Num(v.depth, "width"), 0) + "x" + Fixed(Num(v.depth, "height"), 0));
      } else {
        html << "<li>no depth map</li>";
      }
      if (v.fusion.is_object()) {
        if (v.fusion.value("fused", false)) {
          html << Li("fused", FormatCount(static_cast<uint64_t>(std::max(0.0, Num(v.fusion, "kept")))) + " px (" +
                                  Percent(Num(v.fusion, "kept_ratio")) + ")")
               << Li("sources", Fixed(Num(v.fusion, "num_sources"), 0));
        } else {
          html << Li("fusion", "skipped " + Str(v.fusion, "skipped"));
        }
      }
      if (v.image) {
        size_t tracked = 0;
        for (const auto& p : v.image->points2D) tracked += p.point3D_id != io::kInvalidPoint3DId;
        html << Li("sparse points seen", FormatCount(tracked));
      } else if (has_model) {
        html << "<li>not registered</li>";
      }
      html << "</ul></div>\n";
    }
    html << "</div></section>\n";
  }
  html << "</main>\n";

  const std::string budget = "Budgets: fused cloud " + FormatCount(options.max_cloud_points) + " points, error cloud " +
                             FormatCount(options.max_error_points) + ", sparse " + FormatCount(options.max_sparse_points) +
                             ", mesh " + FormatCount(options.max_mesh_triangles) +
                             " triangles; at most " + FormatBytes(MaxReportBytes(options, views.size())) +
                             " for this many views.";
  internal::FinishPage(ws, html.str(), PageTail(scripts), budget, on_request, &written, &result);
  result.bound_bytes = MaxReportBytes(options, views.size());
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - timer_start).count();
  LOG_INFO << "report: " << views.size() << " views, " << result.cloud_points << " of " << result.cloud_input_points
           << " fused points shown, " << FormatBytes(result.total_bytes) << " in " << FormatSeconds(seconds);
  for (const std::string& n : notes) LOG_INFO << "report: " << n;
  return result;
}

}  // namespace igev::report
