#include "eval/dtu_eval_run.h"

#include <nlohmann/json.hpp>

#include <cmath>
#include <cstdio>
#include <exception>
#include <limits>
#include <set>
#include <sstream>

#include "io/base/check.h"
#include "io/base/file_util.h"
#include "io/base/logging.h"
#include "io/base/progress.h"
#include "io/point_cloud.h"

namespace igev::eval {
namespace {

std::string FormatFixed(double value, int digits) {
  if (!std::isfinite(value)) return "nan";
  char buffer[64];
  std::snprintf(buffer, sizeof(buffer), "%.*f", digits, value);
  return buffer;
}

// Full precision for machine-readable outputs.
std::string FormatExact(double value) {
  if (!std::isfinite(value)) return "nan";
  char buffer[64];
  std::snprintf(buffer, sizeof(buffer), "%.10g", value);
  return buffer;
}

// CSV field quoting (RFC 4180) for error messages and paths.
std::string CsvField(const std::string& s) {
  if (s.find_first_of(",\"\n") == std::string::npos) return s;
  std::string quoted = "\"";
  for (char c : s) {
    if (c == '"') quoted += '"';
    quoted += c;
  }
  return quoted + "\"";
}

// Markdown table cells cannot hold '|' or newlines.
std::string MarkdownCell(std::string s) {
  for (char& c : s) {
    if (c == '|') c = '/';
    if (c == '\n') c = ' ';
  }
  return s;
}

nlohmann::json JsonNumber(double value) {
  return std::isfinite(value) ? nlohmann::json(value) : nlohmann::json(nullptr);
}

}  // namespace

std::vector<int> DtuTestScans() {
  return {1, 4, 9, 10, 11, 12, 13, 15, 23, 24, 29, 32, 33, 34, 48, 49, 62, 75, 77, 110, 114, 118};
}

bool DtuEvalRunOptions::Check() const {
  THROW_CHECK(!gt_dir.empty()) << "the ground-truth folder is required";
  THROW_CHECK(pred_file.empty() != pred_dir.empty()) << "give either one prediction file or a prediction folder";
  THROW_CHECK(!scans.empty()) << "no scan to evaluate";
  THROW_CHECK(std::set<int>(scans.begin(), scans.end()).size() == scans.size()) << "a scan is listed twice";
  for (int scan : scans) THROW_CHECK_GE(scan, 0) << "scan id";
  if (!pred_file.empty()) {
    THROW_CHECK_EQ(scans.size(), 1u) << "one prediction file scores exactly one scan";
  } else {
    THROW_CHECK(!pattern.empty() || !method.empty()) << "a prediction folder needs a method name or a pattern";
    if (!pattern.empty()) FormatScanPattern(pattern, 0);  // validates the pattern
  }
  eval.Check();
  return true;
}

std::string FormatScanPattern(const std::string& pattern, int scan) {
  std::string out;
  int conversions = 0;
  for (size_t i = 0; i < pattern.size(); ++i) {
    if (pattern[i] != '%') {
      out += pattern[i];
      continue;
    }
    THROW_CHECK_LT(i + 1, pattern.size()) << "pattern '" << pattern << "' ends with '%'";
    if (pattern[i + 1] == '%') {
      out += '%';
      ++i;
      continue;
    }
    size_t j = i + 1;
    const bool zero_pad = pattern[j] == '0';
    if (zero_pad) ++j;
    int width = 0;
    while (j < pattern.size() && std::isdigit(static_cast<unsigned char>(pattern[j]))) {
      width = width * 10 + (pattern[j] - '0');
      THROW_CHECK_LE(width, 32) << "pattern '" << pattern << "': width too large";
      ++j;
    }
    THROW_CHECK(j < pattern.size() && pattern[j] == 'd')
        << "pattern '" << pattern << "': only %d, %Nd and %0Nd conversions are allowed";
    ++conversions;
    std::string digits = std::to_string(scan);
    if (static_cast<int>(digits.size()) < width) {
      digits.insert(0, static_cast<size_t>(width) - digits.size(), zero_pad ? '0' : ' ');
    }
    out += digits;
    i = j;
  }
  THROW_CHECK_EQ(conversions, 1) << "pattern '" << pattern << "' must hold exactly one scan-id conversion";
  return out;
}

std::string DtuPredictionPath(const DtuEvalRunOptions& options, int scan) {
  if (!options.pred_file.empty()) return options.pred_file;
  if (!options.pattern.empty()) return JoinPath(options.pred_dir, FormatScanPattern(options.pattern, scan));
  char name[64];
  std::snprintf(name, sizeof(name), "%03d_l3.ply", scan);
  return JoinPath(options.pred_dir, options.method + name);
}

void ComputeDtuMeans(DtuEvalReport* report) {
  report->num_ok = 0;
  report->num_failed = 0;
  double acc = 0, comp = 0, acc_med = 0, comp_med = 0;
  for (const DtuScanReport& s : report->scans) {
    if (!s.ok) {
      ++report->num_failed;
      continue;
    }
    ++report->num_ok;
    acc += s.metrics.accuracy;
    comp += s.metrics.completeness;
    acc_med += s.metrics.accuracy_median;
    comp_med += s.metrics.completeness_median;
  }
  const double n = report->num_ok > 0 ? report->num_ok : std::numeric_limits<double>::quiet_NaN();
  // Per-scan means first, then across scans (BaseEvalMain_web.m / ComputeStat_web.m).
  report->accuracy = acc / n;
  report->completeness = comp / n;
  report->overall = (report->accuracy + report->completeness) / 2;
  report->accuracy_median = acc_med / n;
  report->completeness_median = comp_med / n;
}

DtuEvalReport RunDtuEval(const DtuEvalRunOptions& options) {
  options.Check();
  options.eval.Print();
  if (!options.out_dir.empty()) CreateDirs(options.out_dir);
  DtuEvalReport report;
  ProgressReporter progress("DTU evaluation", static_cast<int>(options.scans.size()));
  for (int scan : options.scans) {
    LogHeading("DTU scan " + std::to_string(scan));
    DtuScanReport s;
    s.scan = scan;
    s.prediction = DtuPredictionPath(options, scan);
    Timer timer;
    try {
      const DtuGroundTruth gt = ReadDtuGroundTruth(options.gt_dir, scan, options.allow_missing_plane);
      LOG_INFO << "scan " << scan << ": " << gt.stl_points.size() << " STL points, ObsMask "
               << gt.obs_mask.dims.transpose() << " at " << gt.obs_mask.res << " mm";
      std::vector<Eigen::Vector3d> prediction = ReadDtuPrediction(s.prediction, options.eval);
      LOG_INFO << "scan " << scan << ": read " << prediction.size() << " prediction points from "
               << s.prediction << " (" << FormatDuration(timer.ElapsedSeconds()) << ")";
      const bool vis = options.write_error_clouds && !options.out_dir.empty();
      DtuEvalDetails details;
      s.metrics = EvaluateDtuPoints(std::move(prediction), gt, options.eval, s.prediction,
                                    vis ? &details : nullptr);
      if (vis) WriteDtuErrorClouds(options.out_dir, scan, details, gt, options.eval);
      s.ok = true;
      LOG_INFO << "scan " << scan << ": accuracy " << FormatFixed(s.metrics.accuracy, 4)
               << " completeness " << FormatFixed(s.metrics.completeness, 4) << " overall "
               << FormatFixed(s.metrics.overall, 4);
    } catch (const std::exception& e) {
      s.ok = false;
      s.error = e.what();
      LOG_ERROR << "scan " << scan << " failed: " << s.error;
    }
    s.seconds = timer.ElapsedSeconds();
    report.scans.push_back(s);
    progress.Step("scan " + std::to_string(scan));
  }
  ComputeDtuMeans(&report);
  if (!options.out_dir.empty()) WriteDtuReport(options.out_dir, report, options);
  LOG_INFO << "DTU mean over " << report.num_ok << " scans (" << report.num_failed
           << " failed): accuracy " << FormatFixed(report.accuracy, 4) << " completeness "
           << FormatFixed(report.completeness, 4) << " overall " << FormatFixed(report.overall, 4);
  return report;
}

std::string DtuReportMarkdown(const DtuEvalReport& report) {
  std::ostringstream md;
  md << "| scan | accuracy | completeness | overall | acc. median | comp. median | n_input | n_down | "
        "n_in_bb | n_in_obs | n_gt_above | status |\n";
  md << "|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|:---|\n";
  for (const DtuScanReport& s : report.scans) {
    md << "| " << s.scan << " | ";
    if (s.ok) {
      const DtuScanMetrics& m = s.metrics;
      md << FormatFixed(m.accuracy, 4) << " | " << FormatFixed(m.completeness, 4) << " | "
         << FormatFixed(m.overall, 4) << " | " << FormatFixed(m.accuracy_median, 4) << " | "
         << FormatFixed(m.completeness_median, 4) << " | " << m.n_input << " | " << m.n_down << " | "
         << m.n_in_bb << " | " << m.n_in_obs << " | " << m.n_gt_above << " | ok |\n";
    } else {
      md << "- | - | - | - | - | - | - | - | - | - | failed: " << MarkdownCell(s.error) << " |\n";
    }
  }
  md << "| **mean** | **" << FormatFixed(report.accuracy, 4) << "** | **"
     << FormatFixed(report.completeness, 4) << "** | **" << FormatFixed(report.overall, 4) << "** | "
     << FormatFixed(report.accuracy_median, 4) << " | " << FormatFixed(report.completeness_median, 4)
     << " | | | | | | " << report.num_ok << " scored, " << report.num_failed << " failed |\n";
  return md.str();
}

std::string DtuReportCsv(const DtuEvalReport& report) {
  std::ostringstream csv;
  csv << "scan,status,accuracy,completeness,overall,accuracy_median,completeness_median,n_input,n_down,"
         "n_in_bb,n_in_obs,n_gt,n_gt_above,n_acc,n_comp,seconds,prediction,error\n";
  for (const DtuScanReport& s : report.scans) {
    const DtuScanMetrics& m = s.metrics;
    csv << s.scan << "," << (s.ok ? "ok" : "failed") << ",";
    if (s.ok) {
      csv << FormatExact(m.accuracy) << "," << FormatExact(m.completeness) << "," << FormatExact(m.overall)
          << "," << FormatExact(m.accuracy_median) << "," << FormatExact(m.completeness_median) << ","
          << m.n_input << "," << m.n_down << "," << m.n_in_bb << "," << m.n_in_obs << "," << m.n_gt << ","
          << m.n_gt_above << "," << m.n_acc << "," << m.n_comp;
    } else {
      csv << ",,,,,,,,,,,,";
    }
    csv << "," << FormatFixed(s.seconds, 2) << "," << CsvField(s.prediction) << "," << CsvField(s.error) << "\n";
  }
  csv << "mean,," << FormatExact(report.accuracy) << "," << FormatExact(report.completeness) << ","
      << FormatExact(report.overall) << "," << FormatExact(report.accuracy_median) << ","
      << FormatExact(report.completeness_median) << ",,,,,,,,,,,\n";
  return csv.str();
}

std::string DtuReportJson(const DtuEvalReport& report, const DtuEvalRunOptions& options) {
  nlohmann::json j;
  const DtuEvalOptions& e = options.eval;
  j["options"] = {{"gt_dir", options.gt_dir},
                  {"mode", DtuEvalModeName(e.mode)},
                  {"downsample_density", e.downsample_density},
                  {"patch_size", e.patch_size},
                  {"max_dist", e.max_dist},
                  {"visualize_threshold", e.visualize_threshold},
                  {"shuffle_seed", e.shuffle_seed < 0 ? nlohmann::json(nullptr) : nlohmann::json(e.shuffle_seed)},
                  {"allow_missing_plane", options.allow_missing_plane}};
  nlohmann::json scans = nlohmann::json::array();
  for (const DtuScanReport& s : report.scans) {
    nlohmann::json js = {{"scan", s.scan}, {"status", s.ok ? "ok" : "failed"}, {"prediction", s.prediction},
                         {"seconds", s.seconds}};
    if (s.ok) {
      const DtuScanMetrics& m = s.metrics;
      js["accuracy"] = m.accuracy;
      js["completeness"] = m.completeness;
      js["overall"] = m.overall;
      js["accuracy_median"] = m.accuracy_median;
      js["completeness_median"] = m.completeness_median;
      js["counts"] = {{"n_input", m.n_input},   {"n_down", m.n_down}, {"n_in_bb", m.n_in_bb},
                      {"n_in_obs", m.n_in_obs}, {"n_gt", m.n_gt},     {"n_gt_above", m.n_gt_above},
                      {"n_acc", m.n_acc},       {"n_comp", m.n_comp}};
    } else {
      js["error"] = s.error;
    }
    scans.push_back(js);
  }
  j["scans"] = scans;
  j["mean"] = {{"num_scored", report.num_ok},
               {"num_failed", report.num_failed},
               {"accuracy", JsonNumber(report.accuracy)},
               {"completeness", JsonNumber(report.completeness)},
               {"overall", JsonNumber(report.overall)},
               {"accuracy_median", JsonNumber(report.accuracy_median)},
               {"completeness_median", JsonNumber(report.completeness_median)}};
  return j.dump(2) + "\n";
}

void WriteDtuReport(const std::string& out_dir, const DtuEvalReport& report, const DtuEvalRunOptions& options) {
  CreateDirs(out_dir);
  const std::string md = DtuReportMarkdown(report);
  const std::string csv = DtuReportCsv(report);
  const std::string json = DtuReportJson(report, options);
  WriteFileAtomically(JoinPath(out_dir, "dtu_eval.md"), [&](std::ostream& out) { out << md; }, false);
  WriteFileAtomically(JoinPath(out_dir, "dtu_eval.csv"), [&](std::ostream& out) { out << csv; }, false);
  WriteFileAtomically(JoinPath(out_dir, "dtu_eval.json"), [&](std::ostream& out) { out << json; }, false);
  LOG_INFO << "Wrote " << JoinPath(out_dir, "dtu_eval.{md,csv,json}");
}

void WriteDtuErrorClouds(const std::string& out_dir, int scan, const DtuEvalDetails& details,
                         const DtuGroundTruth& gt, const DtuEvalOptions& options) {
  THROW_CHECK_EQ(details.down_points.size(), details.down_dist.size());
  THROW_CHECK_EQ(gt.stl_points.size(), details.stl_dist.size());
  auto make_cloud = [&](const std::vector<Eigen::Vector3d>& points, const std::vector<double>& dist) {
    io::PointCloud cloud;
    cloud.points.resize(points.size());
    cloud.colors.resize(points.size());
    for (size_t i = 0; i < points.size(); ++i) {
      cloud.points[i] = points[i].cast<float>();
      cloud.colors[i] = DtuErrorColor(dist[i], options.visualize_threshold, options.max_dist);
    }
    return cloud;
  };
  char name[64];
  std::snprintf(name, sizeof(name), "vis_%03d_d2s.ply", scan);
  io::WritePointCloudPly(JoinPath(out_dir, name), make_cloud(details.down_points, details.down_dist));
  std::snprintf(name, sizeof(name), "vis_%03d_s2d.ply", scan);
  io::WritePointCloudPly(JoinPath(out_dir, name), make_cloud(gt.stl_points, details.stl_dist));
  LOG_INFO << "scan " << scan << ": wrote the error clouds "
           << JoinPath(out_dir, FormatScanPattern("vis_%03d_{d2s,s2d}.ply", scan));
}

}  // namespace igev::eval
