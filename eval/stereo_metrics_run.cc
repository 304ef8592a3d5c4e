#include "eval/stereo_metrics_run.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <iomanip>
#include <limits>
#include <sstream>

#include <nlohmann/json.hpp>

#include "io/base/check.h"
#include "io/base/file_util.h"
#include "io/base/logging.h"
#include "io/base/progress.h"
#include "io/image_io.h"

namespace igev::eval {
namespace {

std::string Fixed(double v, int digits) {
  if (!std::isfinite(v)) return std::isnan(v) ? "-" : "inf";
  std::ostringstream out;
  out << std::fixed << std::setprecision(digits) << v;
  return out.str();
}

std::string CsvNumber(double v) {
  if (!std::isfinite(v)) return std::isnan(v) ? "" : "inf";
  std::ostringstream out;
  out << std::setprecision(8) << v;
  return out.str();
}

nlohmann::json JsonNumber(double v) {
  if (std::isfinite(v)) return v;
  return nullptr;
}

nlohmann::json ValuesJson(const StereoMetricValues& v) {
  nlohmann::json j;
  j["pixels"] = v.num_pixels;
  j["images"] = v.num_images;
  j["epe"] = JsonNumber(v.epe);
  for (int i = 0; i < kNumBadThresholds; ++i) {
    j["bad" + std::to_string(static_cast<int>(kBadThresholds[i]))] = JsonNumber(v.bad[i]);
  }
  j["d1_kitti"] = JsonNumber(v.d1_kitti);
  j["d1_3px"] = JsonNumber(v.d1_3px());
  return j;
}

// The metric columns shared by every table.
std::string MetricCells(const StereoMetricValues& v) {
  std::string s = " " + std::to_string(v.num_pixels) + " | " + Fixed(v.epe, 3);
  for (double b : v.bad) s += " | " + Fixed(b, 2);
  s += " | " + Fixed(v.d1_kitti, 2) + " | " + Fixed(v.d1_3px(), 2) + " |";
  return s;
}

std::string CsvCells(const StereoMetricValues& v) {
  std::string s = std::to_string(v.num_pixels) + "," + CsvNumber(v.epe);
  for (double b : v.bad) s += "," + CsvNumber(b);
  s += "," + CsvNumber(v.d1_kitti) + "," + CsvNumber(v.d1_3px());
  return s;
}

// The region a headline is read from when the dataset lacks the authors' one.
bool UseNoc(const StereoHeadline& h, const StereoMethodSummary& s) { return h.region == "noc" && s.has_noc; }

double HeadlineOf(const StereoHeadline& h, const StereoMethodSummary& s) {
  const bool noc = UseNoc(h, s);
  const StereoMetricValues& v =
      h.aggregation == "pooled" ? (noc ? s.pooled_noc : s.pooled_all) : (noc ? s.mean_noc : s.mean_all);
  return HeadlineValue(h.name, v);
}

// One markdown table cell: no line breaks or pipes.
std::string MdCell(std::string s) {
  for (char& c : s) {
    if (c == '|' || c == '\n' || c == '\r') c = ' ';
  }
  return s;
}

std::string SafeFileName(const std::string& name) {
  std::string out = name;
  for (char& c : out) {
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-' || c == '.')) c = '_';
  }
  return out;
}

// Largest finite GT value (the preview colour range), at least 1.
float MaxFinite(const cv::Mat& map) {
  float hi = 1;
  for (int r = 0; r < map.rows; ++r) {
    const float* p = map.ptr<float>(r);
    for (int c = 0; c < map.cols; ++c) {
      if (std::isfinite(p[c])) hi = std::max(hi, p[c]);
    }
  }
  return hi;
}

cv::Mat ToKittiPng16(const cv::Mat& disp) {
  cv::Mat out(disp.size(), CV_16UC1);
  for (int r = 0; r < disp.rows; ++r) {
    const float* d = disp.ptr<float>(r);
    uint16_t* o = out.ptr<uint16_t>(r);
    for (int c = 0; c < disp.cols; ++c) {
      const float v = std::isfinite(d[c]) ? std::round(d[c] * 256.0f) : 0.0f;
      o[c] = static_cast<uint16_t>(std::clamp(v, 0.0f, 65535.0f));
    }
  }
  return out;
}

}  // namespace

StereoBenchmark BenchmarkOf(io::StereoDataset dataset) {
  switch (dataset) {
    case io::StereoDataset::kKitti: return StereoBenchmark::kKitti;
    case io::StereoDataset::kSceneFlow: return StereoBenchmark::kSceneFlow;
    case io::StereoDataset::kEth3d: return StereoBenchmark::kEth3d;
    case io::StereoDataset::kMiddlebury2014:
    case io::StereoDataset::kMiddlebury2001: return StereoBenchmark::kMiddlebury;
  }
  return StereoBenchmark::kMiddlebury;
}

SgbmStereoMethod::SgbmStereoMethod(const SgbmOptions& options, io::StereoDataset dataset, double max_disparity_override)
    : matcher_(options), dataset_(dataset), max_disparity_override_(max_disparity_override) {}

std::string SgbmStereoMethod::description() const {
  const SgbmOptions& o = matcher_.options();
  const int cn = o.use_color ? 3 : 1;
  std::ostringstream out;
  out << "OpenCV " << CV_VERSION << " StereoSGBM mode=" << SgbmModeName(o.mode) << " blockSize=" << o.block_size
      << " P1=" << o.p1_factor << "*" << cn << "*bs^2 P2=" << o.p2_factor << "*" << cn << "*bs^2"
      << " uniquenessRatio=" << o.uniqueness_ratio << " speckleWindowSize=" << o.speckle_window_size
      << " speckleRange=" << o.speckle_range << " disp12MaxDiff=" << o.disp12_max_diff
      << " preFilterCap=" << o.pre_filter_cap << " numDisparities="
      << (o.num_disparities > 0 ? std::to_string(o.num_disparities)
                                : max_disparity_override_ > 0 ? "ceil16(" + Fixed(max_disparity_override_, 0) + "+1)"
                                                              : std::string("ceil16(dataset max disparity + 1)"))
      << (o.fill_invalid ? ", holes filled by KITTI background interpolation" : ", holes left invalid")
      << (o.input_scale != 1.0 ? ", on the pair resized by " + Fixed(o.input_scale, 2) : std::string());
  return out.str();
}

cv::Mat SgbmStereoMethod::Compute(const cv::Mat& left_rgb, const cv::Mat& right_rgb, const io::StereoSampleInfo& info) {
  double max_disp = max_disparity_override_;
  if (max_disp <= 0) max_disp = info.max_disparity > 0 ? info.max_disparity : SgbmDefaultMaxDisparity(dataset_);
  return matcher_.Match(left_rgb, right_rgb, max_disp);
}

void StereoEvalOptions::Check() const {
  THROW_CHECK(!root.empty()) << "the dataset root is required";
  THROW_CHECK(error_clip_px > 0) << "error_clip_px must be > 0, got " << error_clip_px;
  THROW_CHECK(max_pairs >= 0) << "max_pairs must be >= 0, got " << max_pairs;
  dataset_options.Check();
  metrics.Check();
}

StereoEvalReport RunStereoEval(const StereoEvalOptions& options, const std::vector<StereoMethod*>& methods) {
  options.Check();
  THROW_CHECK(!methods.empty()) << "no stereo method to evaluate";
  StereoEvalReport report;
  report.dataset = options.dataset;
  report.root = options.root;
  report.metrics = options.metrics;

  std::vector<io::StereoSampleInfo> infos = io::ListStereoSamples(options.dataset, options.root, options.dataset_options);
  if (!options.only_pairs.empty()) {
    std::vector<io::StereoSampleInfo> kept;
    for (const std::string& name : options.only_pairs) {
      auto it = std::find_if(infos.begin(), infos.end(), [&](const io::StereoSampleInfo& i) { return i.name == name; });
      if (it == infos.end()) THROW_DATA_ERROR(options.root) << "no pair named '" << name << "'";
      kept.push_back(*it);
    }
    infos = kept;
  }
  if (options.max_pairs > 0 && static_cast<int>(infos.size()) > options.max_pairs) infos.resize(options.max_pairs);

  if (!options.out_dir.empty()) {
    CreateDirs(options.out_dir);
    if (options.write_maps) {
      CreateDirs(JoinPath(options.out_dir, "gt"));
      for (StereoMethod* m : methods) CreateDirs(JoinPath(options.out_dir, m->name()));
    }
  }
  LogHeading("Stereo evaluation: " + io::StereoDatasetName(options.dataset) + " (" + std::to_string(infos.size()) +
             " pairs, " + options.root + ")");
  for (StereoMethod* m : methods) LOG_INFO << m->name() << ": " << m->description();

  ProgressReporter progress("stereo eval", static_cast<int>(infos.size()));
  for (const io::StereoSampleInfo& info : infos) {
    report.pairs.push_back(info.name);
    io::StereoSample sample;
    cv::Mat left, right;
    std::string load_error;
    try {
      sample = io::LoadStereoSample(info);
      left = io::ReadImageRgb(info.left_path);
      right = io::ReadImageRgb(info.right_path);
    } catch (const std::exception& e) {
      load_error = e.what();
    }
    std::string label = info.name;
    const float preview_hi = load_error.empty() ? MaxFinite(sample.gt) : 1.0f;
    if (load_error.empty() && options.write_maps && !options.out_dir.empty()) {
      io::WriteImageRgb(JoinPath(options.out_dir, "gt/" + SafeFileName(info.name) + "_disp.png"),
                        io::ColorizeMap(sample.gt, 0, preview_hi));
    }
    for (StereoMethod* method : methods) {
      StereoPairResult result;
      result.pair = info.name;
      result.method = method->name();
      if (!load_error.empty()) {
        result.error = load_error;
        LOG_WARNING << "Skipping " << info.name << " for " << method->name() << ", because: " << load_error;
        report.results.push_back(result);
        continue;
      }
      result.width = left.cols;
      result.height = left.rows;
      try {
        Timer timer;
        const cv::Mat pred = method->Compute(left, right, info);
        result.seconds = timer.ElapsedSeconds();
        THROW_CHECK(pred.type() == CV_32FC1 && pred.size() == sample.gt.size())
            << method->name() << " returned a " << pred.cols << "x" << pred.rows << " map of type " << pred.type()
            << ", expected CV_32FC1 " << sample.gt.cols << "x" << sample.gt.rows;
        result.errors = ComputeStereoImageErrors(pred, sample.gt, sample.valid, sample.nonocc, options.metrics);
        result.ok = true;
        if (options.write_maps && !options.out_dir.empty()) {
          const std::string base = JoinPath(JoinPath(options.out_dir, method->name()), SafeFileName(info.name));
          io::WriteImageRgb(base + "_disp.png", io::ColorizeMap(pred, 0, preview_hi, /*invalid_nonpositive=*/false));
          io::WriteImageRaw(base + "_disp16.png", ToKittiPng16(pred));
          const cv::Mat error = StereoErrorMap(pred, sample.gt, sample.valid, options.metrics);
          io::WriteImageRgb(base + "_error.png", ColorizeStereoError(error, options.error_clip_px));
        }
        const StereoMetricValues all = ToValues(result.errors.all);
        label += " " + method->name() + ": EPE " + Fixed(all.epe, 2) + " bad-2 " + Fixed(all.bad[1], 1) + "% (" +
                 Fixed(result.seconds, 1) + " s)";
      } catch (const std::exception& e) {
        result.ok = false;
        result.error = e.what();
        LOG_WARNING << method->name() << " failed on " << info.name << ": " << e.what();
      }
      report.results.push_back(result);
    }
    progress.Step(label);
  }
  SummarizeStereoReport(&report, methods);
  if (!options.out_dir.empty()) WriteStereoReport(report, options.out_dir);
  return report;
}

void SummarizeStereoReport(StereoEvalReport* report, const std::vector<StereoMethod*>& methods) {
  report->summaries.clear();
  report->num_failed = 0;
  for (StereoMethod* method : methods) {
    StereoMethodSummary s;
    s.method = method->name();
    s.description = method->description();
    std::vector<StereoErrorCounts> all, noc;
    bool every_noc = true;
    double seconds = 0;
    for (const StereoPairResult& r : report->results) {
      if (r.method != s.method) continue;
      if (!r.ok) {
        ++s.num_failed;
        continue;
      }
      ++s.num_ok;
      seconds += r.seconds;
      all.push_back(r.errors.all);
      if (r.errors.has_noc) noc.push_back(r.errors.noc);
      every_noc = every_noc && r.errors.has_noc;
    }
    s.has_noc = s.num_ok > 0 && every_noc;
    s.mean_all = MeanOfImages(all);
    s.pooled_all = Pooled(all);
    s.mean_noc = MeanOfImages(noc);
    s.pooled_noc = Pooled(noc);
    s.mean_seconds = s.num_ok > 0 ? seconds / s.num_ok : std::numeric_limits<double>::quiet_NaN();
    report->num_failed += s.num_failed;
    report->summaries.push_back(s);
  }
}

std::string StereoReportMarkdown(const StereoEvalReport& report) {
  std::ostringstream md;
  const auto headlines = AuthorsProtocol(BenchmarkOf(report.dataset));
  md << "# Stereo evaluation: " << io::StereoDatasetName(report.dataset) << "\n\n";
  md << "Dataset folder `" << report.root << "`, " << report.pairs.size() << " pairs.\n\n";
  md << "err = |pred - gt| in pixels, evaluated where the GT is known";
  if (report.metrics.max_gt_disparity > 0) md << " and |gt| < " << report.metrics.max_gt_disparity;
  md << ". bad-t = % of err > t px. D1-KITTI = % of err > 3 px and > 5 % of |gt| (official KITTI). "
        "D1 >3px = % of err > 3 px (what evaluate_stereo.py calls D1). Region all = every valid GT pixel, "
        "noc = non-occluded (where the dataset has a mask). Aggregation mean = mean over images of each "
        "image's value; pooled = over all pixels of all images.\n\n";
  md << "## Headline (authors' evaluate_stereo.py protocol)\n\n| method |";
  for (const StereoHeadline& h : headlines) md << " " << h.name << " (" << h.region << ", " << h.aggregation << ") |";
  md << " pairs | s/pair |\n|---|";
  for (size_t i = 0; i < headlines.size(); ++i) md << "---|";
  md << "---|---|\n";
  for (const StereoMethodSummary& s : report.summaries) {
    md << "| " << s.method << " |";
    for (const StereoHeadline& h : headlines) {
      md << " " << Fixed(HeadlineOf(h, s), h.name == "EPE" ? 3 : 2);
      if (h.region == "noc" && !UseNoc(h, s)) md << " (all: no mask)";
      md << " |";
    }
    md << " " << s.num_ok << (s.num_failed ? " (+" + std::to_string(s.num_failed) + " failed)" : "") << " | "
       << Fixed(s.mean_seconds, 2) << " |\n";
  }
  md << "\n## Means\n\n| method | region | aggregation | pixels | EPE | bad-1 | bad-2 | bad-3 | bad-4 | D1-KITTI | D1 >3px |\n"
        "|---|---|---|---|---|---|---|---|---|---|---|\n";
  for (const StereoMethodSummary& s : report.summaries) {
    md << "| " << s.method << " | all | mean |" << MetricCells(s.mean_all) << "\n";
    md << "| " << s.method << " | all | pooled |" << MetricCells(s.pooled_all) << "\n";
    if (s.has_noc) {
      md << "| " << s.method << " | noc | mean |" << MetricCells(s.mean_noc) << "\n";
      md << "| " << s.method << " | noc | pooled |" << MetricCells(s.pooled_noc) << "\n";
    }
  }
  md << "\n## Per image\n\n| pair | method | region | pixels | EPE | bad-1 | bad-2 | bad-3 | bad-4 | D1-KITTI | D1 >3px | s |\n"
        "|---|---|---|---|---|---|---|---|---|---|---|---|\n";
  for (const StereoPairResult& r : report.results) {
    if (!r.ok) {
      md << "| " << r.pair << " | " << r.method << " | failed: " << MdCell(r.error) << " | | | | | | | | | |\n";
      continue;
    }
    md << "| " << r.pair << " | " << r.method << " | all |" << MetricCells(ToValues(r.errors.all)) << " "
       << Fixed(r.seconds, 2) << " |\n";
    if (r.errors.has_noc) {
      md << "| " << r.pair << " | " << r.method << " | noc |" << MetricCells(ToValues(r.errors.noc)) << " "
         << Fixed(r.seconds, 2) << " |\n";
    }
  }
  md << "\n## Methods\n\n";
  for (const StereoMethodSummary& s : report.summaries) md << "- " << s.method << ": " << s.description << "\n";
  return md.str();
}

std::string StereoReportCsv(const StereoEvalReport& report) {
  std::ostringstream csv;
  csv << "dataset,pair,method,region,aggregation,pixels,epe,bad1,bad2,bad3,bad4,d1_kitti,d1_3px,seconds,status\n";
  const std::string dataset = io::StereoDatasetName(report.dataset);
  auto quote = [](std::string s) {
    std::replace(s.begin(), s.end(), '"', '\'');
    return "\"" + s + "\"";
  };
  for (const StereoPairResult& r : report.results) {
    if (!r.ok) {
      std::string error = r.error;
      std::replace(error.begin(), error.end(), '\n', ' ');
      csv << dataset << "," << r.pair << "," << r.method << ",,,,,,,,,,,," << quote("failed: " + error) << "\n";
      continue;
    }
    csv << dataset << "," << r.pair << "," << r.method << ",all,image," << CsvCells(ToValues(r.errors.all)) << ","
        << CsvNumber(r.seconds) << ",ok\n";
    if (r.errors.has_noc) {
      csv << dataset << "," << r.pair << "," << r.method << ",noc,image," << CsvCells(ToValues(r.errors.noc)) << ","
          << CsvNumber(r.seconds) << ",ok\n";
    }
  }
  for (const StereoMethodSummary& s : report.summaries) {
    const std::string secs = CsvNumber(s.mean_seconds);
    csv << dataset << ",ALL," << s.method << ",all,mean," << CsvCells(s.mean_all) << "," << secs << ",ok\n";
    csv << dataset << ",ALL," << s.method << ",all,pooled," << CsvCells(s.pooled_all) << "," << secs << ",ok\n";
    if (s.has_noc) {
      csv << dataset << ",ALL," << s.method << ",noc,mean," << CsvCells(s.mean_noc) << "," << secs << ",ok\n";
      csv << dataset << ",ALL," << s.method << ",noc,pooled," << CsvCells(s.pooled_noc) << "," << secs << ",ok\n";
    }
  }
  return csv.str();
}

std::string StereoReportJson(const StereoEvalReport& report) {
  nlohmann::json j;
  j["dataset"] = io::StereoDatasetName(report.dataset);
  j["root"] = report.root;
  j["metrics"] = {{"max_gt_disparity", report.metrics.max_gt_disparity},
                  {"d1_abs_px", report.metrics.d1_abs_px},
                  {"d1_rel", report.metrics.d1_rel},
                  {"aggregation", "mean = mean over images of per-image values; pooled = over all pixels"}};
  j["pairs"] = report.pairs;
  nlohmann::json results = nlohmann::json::array();
  for (const StereoPairResult& r : report.results) {
    nlohmann::json e = {{"pair", r.pair}, {"method", r.method}, {"ok", r.ok}};
    if (!r.ok) {
      e["error"] = r.error;
    } else {
      e["width"] = r.width;
      e["height"] = r.height;
      e["seconds"] = r.seconds;
      e["all"] = ValuesJson(ToValues(r.errors.all));
      if (r.errors.has_noc) e["noc"] = ValuesJson(ToValues(r.errors.noc));
    }
    results.push_back(e);
  }
  j["results"] = results;
  const auto headlines = AuthorsProtocol(BenchmarkOf(report.dataset));
  nlohmann::json summaries = nlohmann::json::array();
  for (const StereoMethodSummary& s : report.summaries) {
    nlohmann::json e = {{"method", s.method},         {"description", s.description},
                        {"num_ok", s.num_ok},         {"num_failed", s.num_failed},
                        {"mean_seconds", JsonNumber(s.mean_seconds)},
                        {"all", {{"mean", ValuesJson(s.mean_all)}, {"pooled", ValuesJson(s.pooled_all)}}}};
    if (s.has_noc) e["noc"] = {{"mean", ValuesJson(s.mean_noc)}, {"pooled", ValuesJson(s.pooled_noc)}};
    nlohmann::json head = nlohmann::json::array();
    for (const StereoHeadline& h : headlines) {
      head.push_back({{"metric", h.name},
                      {"region", UseNoc(h, s) ? "noc" : "all"},
                      {"aggregation", h.aggregation},
                      {"value", JsonNumber(HeadlineOf(h, s))}});
    }
    e["authors_headline"] = head;
    summaries.push_back(e);
  }
  j["summaries"] = summaries;
  j["num_failed"] = report.num_failed;
  return j.dump(2) + "\n";
}

void WriteStereoReport(const StereoEvalReport& report, const std::string& out_dir) {
  CreateDirs(out_dir);
  const std::string md = StereoReportMarkdown(report), csv = StereoReportCsv(report), json = StereoReportJson(report);
  WriteFileAtomically(JoinPath(out_dir, "stereo_eval.md"), [&](std::ostream& out) { out << md; }, false);
  WriteFileAtomically(JoinPath(out_dir, "stereo_eval.csv"), [&](std::ostream& out) { out << csv; }, false);
  WriteFileAtomically(JoinPath(out_dir, "stereo_eval.json"), [&](std::ostream& out) { out << json; }, false);
}

}  // namespace igev::eval
