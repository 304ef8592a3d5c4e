// report.html of a workspace: the HTML of each section (workspace_parts.h), from the inputs and the
// scene that workspace_report.cc prepared.
#include <algorithm>
#include <cmath>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>

#include "io/base/file_util.h"
#include "mvs/pipeline/depth_outputs.h"
#include "report/html.h"
#include "report/report_util.h"
#include "report/workspace_parts.h"

namespace igev::report::internal {
namespace fs = std::filesystem;
using nlohmann::json;

std::string Percent(double fraction, int decimals) {
  return std::isfinite(fraction) ? Fixed(100 * fraction, decimals) + "%" : "-";
}

std::string NowText() {
  const std::time_t now = std::time(nullptr);
  char buf[64];
  std::strftime(buf, sizeof(buf), "%Y-%m-%d %H:%M", std::localtime(&now));
  return buf;
}

namespace {

std::string Li(const std::string& key, const std::string& value) {
  return "<li>" + HtmlEscape(key) + ": " + HtmlEscape(value) + "</li>";
}

size_t TrackedPoints(const io::Image& image) {
  size_t tracked = 0;
  for (const auto& p : image.points2D) tracked += p.point3D_id != io::kInvalidPoint3DId;
  return tracked;
}

// The time COLMAP printed at the end of a step ("Elapsed time: 1.234 [minutes]" or "[seconds]"),
// the last such line of its log; NaN if none.
double ColmapLogSeconds(const std::string& path) {
  std::ifstream in(path);
  static const std::regex pattern(R"(Elapsed time:\s*([0-9.]+)\s*\[(minutes|seconds)\])");
  std::string line;
  double seconds = std::numeric_limits<double>::quiet_NaN();
  std::smatch m;
  while (std::getline(in, line)) {
    if (std::regex_search(line, m, pattern)) {
      seconds = std::stod(m[1].str()) * (m[2].str() == "minutes" ? 60.0 : 1.0);
    }
  }
  return seconds;
}

std::string Header(const WorkspaceInputs& in, const WorkspaceScene& scene, const ReportResult& result) {
  const std::string& ws = in.workspace;
  const std::string ws_name = fs::path(fs::absolute(ws)).lexically_normal().filename().string();
  std::ostringstream headline;
  if (in.has_model) {
    headline << in.model.images.size() << " images registered, " << FormatCount(in.model.points3D.size())
             << " sparse points";
  }
  if (result.cloud_input_points > 0) {
    headline << (headline.tellp() > 0 ? ", " : "") << FormatCount(result.cloud_input_points) << " fused points";
  }
  if (!scene.mesh.is_null()) headline << ", mesh of " << FormatCount(scene.mesh["triangles"].get<size_t>()) << " triangles";
  std::ostringstream html;
  html << "<header><h1>Reconstruction report: " << HtmlEscape(ws_name) << "</h1><p>" << HtmlEscape(headline.str())
       << " &middot; " << HtmlEscape(fs::absolute(ws).lexically_normal().string()) << " &middot; " << NowText()
       << "</p></header>\n<main>\n";
  if (!result.notes.empty()) {
    html << "<section><ul class=\"notes\">";
    for (const std::string& n : result.notes) html << "<li>" << HtmlEscape(n) << "</li>";
    html << "</ul></section>\n";
  }
  return html.str();
}

std::string ViewerSection(const WorkspaceReportOptions& options, const WorkspaceScene& scene,
                          const ReportResult& result) {
  const json& clouds = scene.clouds;
  if (clouds.empty() && scene.cameras.empty()) return "";
  std::ostringstream html;
  html << "<section id=\"viewer\"><h2>3-D view</h2>\n<div class=\"controls\">";
  if (clouds.contains("fused") || scene.has_error) {
    html << "<label>Cloud colours <select id=\"color-mode\">";
    if (clouds.contains("fused")) html << "<option value=\"rgb\">image colours</option>";
    if (scene.has_confidence) html << "<option value=\"confidence\">confidence</option>";
    if (scene.has_error) html << "<option value=\"error\">error to ground truth</option>";
    html << "</select></label><label><input type=\"checkbox\" id=\"show-cloud\" checked> fused cloud</label>";
  }
  if (clouds.contains("sparse")) {
    html << "<label><input type=\"checkbox\" id=\"show-sparse\"" << (clouds.contains("fused") ? "" : " checked")
         << "> sparse points</label>";
  }
  if (!scene.cameras.empty()) html << "<label><input type=\"checkbox\" id=\"show-cameras\" checked> cameras</label>";
  if (!scene.mesh.is_null()) {
    html << "<label><input type=\"checkbox\" id=\"show-mesh\"> mesh (" << FormatBytes(scene.mesh["bytes"].get<uint64_t>())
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
  return html.str();
}

std::string ModelTable(const WorkspaceInputs& in) {
  if (!in.has_model) return "";
  const io::SparseModel& model = in.model;
  const size_t n = model.points3D.size();
  double reprojection_sum = 0, track_sum = 0;
  for (const auto& [id, p] : model.points3D) {
    reprojection_sum += p.error;
    track_sum += p.track.size();
  }
  size_t observations = 0;
  for (const auto& [id, image] : model.images) observations += TrackedPoints(image);
  std::ostringstream html;
  html << "<div><h3>COLMAP model</h3>"
       << KeyValueTable({{"model", in.model_dir},
                         {"images registered", std::to_string(model.images.size())},
                         {"cameras", std::to_string(model.cameras.size())},
                         {"3-D points", FormatCount(n)},
                         {"observations", FormatCount(observations)},
                         {"mean reprojection error", n ? Fixed(reprojection_sum / n, 3) + " px" : "-"},
                         {"mean track length", n ? Fixed(track_sum / n, 2) : "-"}});
  const json& choice = in.model_choice;
  if (choice.is_object() && choice.contains("candidates") && choice["candidates"].size() > 1) {
    HtmlTable t({"attempt", "model", "images", "points", "reproj. px", ""});
    for (const json& c : choice["candidates"]) {
      t.Row().Number(Num(c, "attempt"), 0).Cell(Str(c, "path")).Number(Num(c, "registered_images"), 0)
          .Number(Num(c, "points"), 0).Number(Num(c, "mean_reprojection_error_px"), 3)
          .Cell(Str(c, "path") == Str(choice, "chosen") ? "kept" : "");
    }
    html << "<p class=\"note\">Mapper models (" << HtmlEscape(Str(choice, "rule")) << "):</p>" << t.Render();
  }
  html << "</div>\n";
  return html.str();
}

void TimeRow(HtmlTable* t, const std::string& stage, double seconds, const std::string& source) {
  t->Row().Cell(stage).Raw(HtmlEscape(FormatSeconds(seconds)), std::to_string(seconds)).Cell(source);
}

// Stage times: igev_mvs run's record, COLMAP's logs, the depth maps' sum and fusion.
std::string StageTimesTable(const WorkspaceInputs& in) {
  const std::string& ws = in.workspace;
  HtmlTable t({"stage", "time", "source"});
  if (in.run_times.is_object() && in.run_times.contains("stages")) {
    for (const json& s : in.run_times["stages"]) {
      TimeRow(&t, Str(s, "name"), Num(s, "seconds"), "logs/run_times.json (latest igev_mvs run)");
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
    if (std::isfinite(seconds)) TimeRow(&t, "COLMAP " + name.substr(7, name.size() - 11), seconds, "logs/" + name);
  }
  if (in.depth_summary.is_object() && in.depth_summary.contains("views")) {
    double sum = 0;
    int counted = 0;
    for (const json& v : in.depth_summary["views"]) {
      if (std::isfinite(Num(v, "seconds"))) {
        sum += Num(v, "seconds");
        ++counted;
      }
    }
    TimeRow(&t, "depth maps (" + std::to_string(counted) + " views)", sum, "depth_summary.json (sum over views)");
  }
  if (std::isfinite(Num(in.fusion_summary, "seconds"))) {
    TimeRow(&t, "fusion", Num(in.fusion_summary, "seconds"), "fusion_summary.json");
  }
  return t.rows() > 0 ? "<div><h3>Stage times</h3>" + t.Render() + "</div>\n" : "";
}

std::string DepthTable(const json& depth_summary) {
  if (!depth_summary.is_object()) return "";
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
  return "<div><h3>Depth maps</h3>" +
         KeyValueTable({{"weights", Str(depth_summary, "weights")},
                        {"views per call", Fixed(Num(depth_summary, "num_views"), 0)},
                        {"iterations", Fixed(Num(depth_summary, "iterations"), 0)},
                        {"device", Str(depth_summary, "device")},
                        {"views done / failed", std::to_string(done) + " / " + std::to_string(failed)},
                        {"mean valid fraction", n ? Percent(valid / n) : "-"},
                        {"mean confidence", n ? Fixed(conf / n, 3) : "-"}}) +
         "</div>\n";
}

std::string FusionTable(const json& fusion_summary) {
  if (!fusion_summary.is_object()) return "";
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
  return "<div><h3>Fusion</h3>" + KeyValueTable(rows) + "</div>\n";
}

std::string AlignmentTable(const json& alignment) {
  if (!alignment.is_object()) return "";
  const json& t = alignment.value("transform", json::object());
  const json& ce = alignment.value("center_error", json::object()).value("all", json::object());
  const json& cr = alignment.value("center_error_relative", json::object());
  const json& ae = alignment.value("angular_error_deg", json::object()).value("all", json::object());
  std::ostringstream html;
  html << "<div><h3>Alignment to the reference cameras</h3>"
       << KeyValueTable({{"reference", Str(alignment, "reference")},
                         {"cameras matched", Fixed(Num(alignment, "num_matched"), 0)},
                         {"outliers", Fixed(Num(alignment, "num_outliers"), 0)},
                         {"scale", Fixed(Num(t, "scale"), 6)},
                         {"rotation", Fixed(Num(t, "rotation_angle_deg"), 3) + " deg"},
                         {"centre error median / max", Fixed(Num(ce, "median"), 5) + " / " + Fixed(Num(ce, "max"), 5)},
                         {"relative to the scene size", Percent(Num(cr, "median"), 3) + " / " + Percent(Num(cr, "max"), 3)},
                         {"angular error median / max",
                          Fixed(Num(ae, "median"), 3) + " / " + Fixed(Num(ae, "max"), 3) + " deg"}});
  if (alignment.contains("cameras") && alignment["cameras"].is_array()) {
    HtmlTable cams({"camera", "centre error", "relative", "angle deg", "outlier"});
    for (const json& c : alignment["cameras"]) {
      cams.Row().Cell(Str(c, "name")).Number(Num(c, "center_error"), 5).Number(100 * Num(c, "center_error_relative"), 3, "%")
          .Number(Num(c, "angular_error_deg"), 3).Cell(c.value("outlier", false) ? "yes" : "");
    }
    html << "<details><summary>per camera</summary>" << cams.Render() << "</details>";
  }
  html << "</div>\n";
  return html.str();
}

std::string CloudEvalTable(const json& cloud_eval) {
  if (!cloud_eval.is_object()) return "";
  HtmlTable t({"threshold", "precision", "recall", "F-score"});
  for (const json& r : cloud_eval.value("thresholds", json::array())) {
    t.Row().Number(Num(r, "threshold"), 4).Number(100 * Num(r, "precision"), 2, "%").Number(100 * Num(r, "recall"), 2, "%")
        .Number(100 * Num(r, "fscore"), 2, "%");
  }
  const auto pair = [&](const std::string& a, const std::string& b, int decimals) {
    return Fixed(Num(cloud_eval, a), decimals) + " / " + Fixed(Num(cloud_eval, b), decimals);
  };
  return "<div><h3>Cloud against the ground truth</h3>" + t.Render() +
         KeyValueTable({{"accuracy mean / median", pair("accuracy_mean", "accuracy_median", 5)},
                        {"completeness mean / median", pair("completeness_mean", "completeness_median", 5)},
                        {"points used (prediction / truth)", pair("num_prediction_used", "num_ground_truth_used", 0)},
                        {"resolution", Fixed(Num(cloud_eval, "resolution"), 4)}}) +
         "</div>\n";
}

// A view's figures: depth map, fusion and sparse points.
std::string ViewFigures(const WorkspaceView& v, bool has_model) {
  std::ostringstream html;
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
    html << Li("sparse points seen", FormatCount(TrackedPoints(*v.image)));
  } else if (has_model) {
    html << "<li>not registered</li>";
  }
  return html.str();
}

std::string Gallery(const std::vector<WorkspaceView>& views, bool has_model, bool has_viewer) {
  if (views.empty()) return "";
  std::ostringstream html;
  html << "<section id=\"gallery\"><h2>Views (" << views.size() << ")</h2><div class=\"gallery\">\n";
  for (size_t i = 0; i < views.size(); ++i) {
    const WorkspaceView& v = views[i];
    const std::string stem = mvs::ViewStem(v.name);
    html << "<div class=\"view-card\" data-view=\"" << i << "\" data-camera=\"" << v.camera << "\"><div class=\"name\"><span>"
         << HtmlEscape(v.name) << "</span>"
         << (v.camera >= 0 && has_viewer ? "<button class=\"locate\">show camera</button>" : "") << "</div>";
    html << "<div class=\"thumbs\">";
    const std::pair<std::string, std::string> cells[] = {{v.image_thumb, "images/" + v.name},
                                                         {v.depth_thumb, "previews/" + stem + "_depth.png"},
                                                         {v.confidence_thumb, "previews/" + stem + "_confidence.png"}};
    const char* what[] = {"image", "depth", "confidence"};
    for (int k = 0; k < 3; ++k) {
      if (cells[k].first.empty()) {
        html << "<span class=\"missing\">no " << what[k] << "</span>";
      } else {
        html << "<a href=\"" << UrlPath(cells[k].second) << "\" data-check title=\"" << what[k] << " (full size)\"><img src=\""
             << UrlPath(cells[k].first) << "\" alt=\"" << what[k] << " of " << HtmlEscape(v.name) << "\"></a>";
      }
    }
    html << "</div><ul class=\"figures\">" << ViewFigures(v, has_model) << "</ul></div>\n";
  }
  html << "</div></section>\n";
  return html.str();
}

}  // namespace

std::string WorkspacePageBody(const WorkspaceReportOptions& options, const WorkspaceInputs& in,
                              const std::vector<WorkspaceView>& views, const WorkspaceScene& scene,
                              const ReportResult& result) {
  const std::string ws_name = fs::path(fs::absolute(in.workspace)).lexically_normal().filename().string();
  std::string html = PageHead("Reconstruction report: " + ws_name);
  html += Header(in, scene, result);
  html += ViewerSection(options, scene, result);
  html += "<section id=\"figures\"><h2>Run</h2><div class=\"tables\">\n";
  html += ModelTable(in) + StageTimesTable(in) + DepthTable(in.depth_summary) + FusionTable(in.fusion_summary) +
          AlignmentTable(in.alignment) + CloudEvalTable(in.cloud_eval);
  html += "</div></section>\n";
  html += Gallery(views, in.has_model, result.has_viewer);
  html += "</main>\n";
  return html;
}

}  // namespace igev::report::internal
