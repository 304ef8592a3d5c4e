// report.html of an evaluation folder (report.h). Inputs, as the evaluations write them:
//   igev_eval_stereo (eval/stereo_metrics_run.cc): stereo_eval.json; per (pair, method)
//     <method>/<safe pair>_error.png and _disp.png, gt/<safe pair>_disp.png, where <safe pair> is the
//     pair name with every character outside [A-Za-z0-9_.-] replaced by '_'.
//   igev_eval_dtu (eval/dtu_eval_run.cc): dtu_eval.json; vis_%03d_d2s.ply (the prediction coloured
//     by its distance to the STL) and vis_%03d_s2d.ply (the STL by its distance to the prediction).
//   igev_eval_mvs (eval/multiview_eval.cc): mvs_eval.json; per set <set>/<method>_error.png and
//     _disp.png, <set>/gt_disp.png.
// The maps are linked where they are (they are not copied into report/); the DTU clouds are thinned
// and packed into report/vis_%03d_{d2s,s2d}.js, loaded on a click.
#include <cctype>
#include <cstdio>
#include <sstream>

#include "io/base/check.h"
#include "io/base/file_util.h"
#include "io/base/logging.h"
#include "io/point_cloud.h"
#include "report/cloud_pack.h"
#include "report/html.h"
#include "report/report.h"
#include "report/report_util.h"

namespace igev::report {
using internal::Num;
using internal::ReadJsonFile;
using internal::Str;
using nlohmann::json;

namespace {

std::string SafeFileName(const std::string& name) {
  std::string out = name;
  for (char& c : out) {
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-' || c == '.')) c = '_';
  }
  return out;
}

// An image cell: a lazy thumbnail linking the full map, or "-" when the file is missing.
std::string MapCell(const std::string& dir, const std::string& relative, const std::string& alt) {
  if (!FileExists(JoinPath(dir, relative))) return "-";
  const std::string url = UrlPath(relative);
  return "<a href=\"" + url + "\"><img class=\"map\" loading=\"lazy\" src=\"" + url + "\" alt=\"" + HtmlEscape(alt) +
         "\"></a>";
}

json ReadEvalJson(const std::string& dir, const std::string& name) {
  const std::string path = JoinPath(dir, name);
  if (!FileExists(path)) THROW_DATA_ERROR(path) << "missing (run the evaluation with --out " << dir << " first)";
  return ReadJsonFile(path);
}

std::string Header(const std::string& title, const std::string& subtitle) {
  return PageHead(title) + "<header><h1>" + HtmlEscape(title) + "</h1><p>" + HtmlEscape(subtitle) +
         "</p></header>\n<main>\n";
}

constexpr const char* kMapsNote =
    "Error maps are the evaluation's own PNGs beside its tables (linked, not copied, so not counted in the page "
    "size); click one for the full size.";

}  // namespace

ReportResult WriteStereoEvalReport(const EvalReportOptions& options) {
  const std::string& dir = options.dir;
  const json j = ReadEvalJson(dir, "stereo_eval.json");
  ReportResult result;
  std::set<std::string> written;
  WriteAssets(dir, /*with_viewer=*/false, options.three_js_dir, &written);
  internal::WriteText(dir, "report/data.js", "window.IGEV_REPORT = " + json({{"kind", "stereo"}}).dump() + ";\n",
                      &written);
  std::ostringstream html;
  html << Header("Stereo evaluation: " + Str(j, "dataset"), Str(j, "root"));

  html << "<section><h2>Summary</h2>";
  HtmlTable summary({"method", "pairs", "failed", "EPE", "bad-1 %", "bad-2 %", "bad-3 %", "D1 %", "mean time s"});
  for (const json& s : j.value("summaries", json::array())) {
    const json& mean = s.value("all", json::object()).value("mean", json::object());
    summary.Row().Cell(Str(s, "method")).Number(Num(s, "num_ok"), 0).Number(Num(s, "num_failed"), 0)
        .Number(Num(mean, "epe"), 3).Number(Num(mean, "bad1"), 2).Number(Num(mean, "bad2"), 2).Number(Num(mean, "bad3"), 2)
        .Number(Num(mean, "d1_kitti"), 2).Number(Num(s, "mean_seconds"), 2);
  }
  html << summary.Render() << "<p class=\"note\">Means over pairs, all valid pixels (the tables of stereo_eval.md have "
       << "the pooled and non-occluded figures). ";
  for (const json& s : j.value("summaries", json::array())) {
    html << "<b>" << HtmlEscape(Str(s, "method")) << "</b>: " << HtmlEscape(Str(s, "description")) << " ";
  }
  html << "</p></section>\n";

  html << "<section><h2>Pairs</h2><p class=\"note\">" << kMapsNote << " Click a header to sort.</p>";
  HtmlTable t({"pair", "method", "size", "EPE", "bad-1 %", "bad-2 %", "bad-3 %", "D1 %", "noc bad-2 %", "time s", "error map",
               "disparity", "ground truth"});
  for (const json& r : j.value("results", json::array())) {
    const std::string pair = Str(r, "pair"), method = Str(r, "method"), safe = SafeFileName(pair);
    t.Row().Cell(pair).Cell(method);
    if (!r.value("ok", false)) {
      t.Raw("<span class=\"status-failed\">failed</span>", "").Raw(HtmlEscape(Str(r, "error")), "");
      for (int k = 0; k < 9; ++k) t.Raw("", "");
      continue;
    }
    const json& a = r.value("all", json::object());
    const json& noc = r.value("noc", json::object());
    t.Raw(HtmlEscape(Fixed(Num(r, "width"), 0) + "x" + Fixed(Num(r, "height"), 0)), std::to_string(Num(r, "width") * Num(r, "height")))
        .Number(Num(a, "epe"), 3).Number(Num(a, "bad1"), 2).Number(Num(a, "bad2"), 2).Number(Num(a, "bad3"), 2)
        .Number(Num(a, "d1_kitti"), 2).Number(Num(noc, "bad2"), 2).Number(Num(r, "seconds"), 2)
        .Raw(MapCell(dir, method + "/" + safe + "_error.png", "error map"))
        .Raw(MapCell(dir, method + "/" + safe + "_disp.png", "disparity"))
        .Raw(MapCell(dir, "gt/" + safe + "_disp.png", "ground truth"));
  }
  html << t.Render() << "</section>\n</main>\n";
  internal::FinishPage(dir, html.str(), PageTail({"report/data.js"}), "", {}, &written, &result);
  return result;
}

ReportResult WriteMvsEvalReport(const EvalReportOptions& options) {
  const std::string& dir = options.dir;
  const json j = ReadEvalJson(dir, "mvs_eval.json");
  ReportResult result;
  std::set<std::string> written;
  WriteAssets(dir, /*with_viewer=*/false, options.three_js_dir, &written);
  internal::WriteText(dir, "report/data.js", "window.IGEV_REPORT = " + json({{"kind", "mvs"}}).dump() + ";\n", &written);
  std::ostringstream html;
  html << Header("Multi-view depth evaluation", std::to_string(j.value("sets", json::array()).size()) + " set(s) in " + dir);
  html << "<section><h2>Sets</h2>";
  HtmlTable sets({"set", "layout", "views", "reference", "size", "evaluated pixels", "ground truth"});
  for (const json& s : j.value("sets", json::array())) {
    sets.Row().Cell(Str(s, "name")).Cell(Str(s, "layout")).Number(Num(s, "views"), 0).Number(Num(s, "reference"), 0)
        .Raw(HtmlEscape(Fixed(Num(s, "width"), 0) + "x" + Fixed(Num(s, "height"), 0)), std::to_string(Num(s, "width") * Num(s, "height")))
        .Number(Num(s, "evaluated_pixels"), 0)
        .Raw(MapCell(dir, Str(s, "name") + "/gt_disp.png", "ground truth"));
  }
  html << sets.Render();
  html << "<ul class=\"note\">";
  for (const json& m : j.value("methods", json::array())) {
    if (m.is_string()) html << "<li>" << HtmlEscape(m.get<std::string>()) << "</li>";
  }
  html << "</ul></section>\n";
  html << "<section><h2>Results</h2><p class=\"note\">Disparity per step (baseline 1); abs-rel is |z - z*| / z* of the "
       << "depth. " << kMapsNote << " Click a header to sort.</p>";
  HtmlTable t({"set", "method", "bad-1 %", "bad-2 %", "bad-3 %", "bad-4 %", "EPE", "abs-rel", "time s", "error map",
               "disparity"});
  for (const json& r : j.value("results", json::array())) {
    const std::string set = Str(r, "set"), method = Str(r, "method");
    t.Row().Cell(set).Cell(method);
    if (!r.value("ok", false)) {
      t.Raw("<span class=\"status-failed\">failed</span>", "").Raw(HtmlEscape(Str(r, "error")), "");
      for (int k = 0; k < 7; ++k) t.Raw("", "");
      continue;
    }
    t.Number(Num(r, "bad1"), 2).Number(Num(r, "bad2"), 2).Number(Num(r, "bad3"), 2).Number(Num(r, "bad4"), 2)
        .Number(Num(r, "epe"), 3).Number(Num(r, "abs_rel"), 4).Number(Num(r, "seconds"), 2)
        .Raw(MapCell(dir, set + "/" + method + "_error.png", "error map"))
        .Raw(MapCell(dir, set + "/" + method + "_disp.png", "disparity"));
  }
  html << t.Render() << "</section>\n</main>\n";
  internal::FinishPage(dir, html.str(), PageTail({"report/data.js"}), "", {}, &written, &result);
  return result;
}

ReportResult WriteDtuEvalReport(const EvalReportOptions& options) {
  THROW_CHECK_GT(options.max_cloud_points, 0u);
  const std::string& dir = options.dir;
  const json j = ReadEvalJson(dir, "dtu_eval.json");
  ReportResult result;
  std::set<std::string> written, on_request;
  result.has_viewer = WriteAssets(dir, /*with_viewer=*/true, options.three_js_dir, &written);

  // Error clouds: each thinned and packed into its own script, loaded when its button is clicked
  // (the first one when the page opens).
  json clouds = json::object();
  std::vector<std::string> scripts = result.has_viewer ? ViewerScripts() : std::vector<std::string>();
  scripts.push_back("report/data.js");
  for (const json& s : j.value("scans", json::array())) {
    const int scan = static_cast<int>(Num(s, "scan"));
    for (const char* kind : {"d2s", "s2d"}) {
      char name[64];
      std::snprintf(name, sizeof(name), "vis_%03d_%s", scan, kind);
      const std::string ply = JoinPath(dir, std::string(name) + ".ply");
      if (!result.has_viewer || !FileExists(ply)) continue;
      const io::PointCloud cloud = io::ReadPointCloudPly(ply);
      const ReportCloud thin = ThinToBudget(cloud.points, cloud.colors, {}, options.max_cloud_points);
      if (thin.size() == 0) continue;
      json meta;
      const std::vector<uint8_t> bytes = PackCloud(thin, &meta);
      const std::string file = std::string("report/") + name + ".js";
      meta["bytes"] = WriteBlobScript(JoinPath(dir, file), name, bytes);
      written.insert(file);
      if (!clouds.empty()) on_request.insert(file);
      Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e300), hi = -lo;
      for (const auto& p : thin.points) {
        lo = lo.cwiseMin(p.cast<double>());
        hi = hi.cwiseMax(p.cast<double>());
      }
      meta["name"] = name;
      meta["blob"] = name;
      meta["file"] = file;
      meta["center"] = {(lo.x() + hi.x()) / 2, (lo.y() + hi.y()) / 2, (lo.z() + hi.z()) / 2};
      meta["radius"] = (hi - lo).norm() / 2;
      meta["label"] = "scan " + std::to_string(scan) + (std::string(kind) == "d2s" ? ": prediction by its distance to the STL"
                                                                                   : ": STL by its distance to the prediction") +
                      " (" + FormatCount(thin.size()) + " of " + FormatCount(thin.input_points) + " points)";
      clouds[name] = meta;
    }
  }
  const json data = {{"kind", "dtu"}, {"viewer_expected", result.has_viewer}, {"eval_clouds", clouds}};
  internal::WriteText(dir, "report/data.js", "window.IGEV_REPORT = " + data.dump() + ";\n", &written);

  std::ostringstream html;
  const json& o = j.value("options", json::object());
  html << Header("DTU evaluation", Str(o, "gt_dir") + " · mode " + Str(o, "mode") + " · downsample " +
                                       Fixed(Num(o, "downsample_density"), 2) + " mm · max distance " +
                                       Fixed(Num(o, "max_dist"), 1) + " mm");
  const json& mean = j.value("mean", json::object());
  html << "<section><h2>Mean</h2>"
       << KeyValueTable({{"scans scored / failed", Fixed(Num(mean, "num_scored"), 0) + " / " + Fixed(Num(mean, "num_failed"), 0)},
                         {"accuracy (mm)", Fixed(Num(mean, "accuracy"), 4)},
                         {"completeness (mm)", Fixed(Num(mean, "completeness"), 4)},
                         {"overall (mm)", Fixed(Num(mean, "overall"), 4)}})
       << "</section>\n";
  if (!clouds.empty()) {
    html << "<section id=\"viewer\"><h2>Error clouds</h2><div class=\"controls\"><span id=\"cloud-label\"></span>"
         << "<label>Point size <input type=\"range\" id=\"point-size\" min=\"1\" max=\"8\" step=\"0.5\" value=\"2\"></label>"
         << "</div><div class=\"viewer-row\"><div class=\"canvas-box\"></div></div><p class=\"note\">Colours as "
         << "DTUeval-python's: blue at 0 to red at " << Fixed(Num(o, "visualize_threshold"), 1)
         << " mm and beyond; each cloud thinned to at most " << FormatCount(options.max_cloud_points)
         << " points for the page (the PLY beside the tables has them all).</p></section>\n";
  }
  html << "<section><h2>Scans</h2><p class=\"note\">Click a header to sort; the buttons show a scan's error cloud above.</p>";
  HtmlTable t({"scan", "status", "accuracy mm", "completeness mm", "overall mm", "acc. median", "comp. median", "time s",
               "error clouds"});
  for (const json& s : j.value("scans", json::array())) {
    const int scan = static_cast<int>(Num(s, "scan"));
    t.Row().Number(scan, 0).Cell(Str(s, "status"));
    if (Str(s, "status") != "ok") {
      t.Raw(HtmlEscape(Str(s, "error")), "");
      for (int k = 0; k < 6; ++k) t.Raw("", "");
      continue;
    }
    std::string buttons;
    for (const char* kind : {"d2s", "s2d"}) {
      char name[64];
      std::snprintf(name, sizeof(name), "vis_%03d_%s", scan, kind);
      if (clouds.contains(name)) buttons += std::string("<button data-cloud=\"") + name + "\">" + kind + "</button> ";
    }
    t.Number(Num(s, "accuracy"), 4).Number(Num(s, "completeness"), 4).Number(Num(s, "overall"), 4)
        .Number(Num(s, "accuracy_median"), 4).Number(Num(s, "completeness_median"), 4).Number(Num(s, "seconds"), 1)
        .Raw(buttons.empty() ? "-" : buttons, "");
  }
  html << t.Render() << "</section>\n</main>\n";
  internal::FinishPage(dir, html.str(), PageTail(scripts), "Error clouds at most " + FormatCount(options.max_cloud_points) +
                                                               " points each (~" + FormatBytes(options.max_cloud_points * 12) +
                                                               ").",
                       on_request, &written, &result);
  return result;
}

}  // namespace igev::report
