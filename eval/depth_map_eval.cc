#include "eval/depth_map_eval.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <iomanip>
#include <sstream>

#include <nlohmann/json.hpp>
#include <opencv2/imgproc.hpp>

#include "eval/stereo_metrics.h"
#include "io/base/check.h"
#include "io/base/file_util.h"
#include "io/base/logging.h"
#include "io/base/progress.h"
#include "io/depth_io.h"
#include "io/image_io.h"

namespace igev::eval {
namespace {

cv::Mat ToGroundTruthSize(const cv::Mat& map, const cv::Size& size) {
  if (map.empty() || map.size() == size) return map;
  cv::Mat resized;
  cv::resize(map, resized, size, 0, 0, cv::INTER_NEAREST);
  return resized;
}

std::string Percent(double share) {
  std::ostringstream s;
  s << std::fixed << std::setprecision(2) << 100.0 * share;
  return s.str();
}

std::string ThresholdLabel(double t) {
  std::ostringstream s;
  s << 100.0 * t << "%";
  return s.str();
}

// {"0.5%": share, ...}: one share per relative threshold.
nlohmann::json SharesByThreshold(const std::vector<double>& shares, const std::vector<double>& thresholds) {
  nlohmann::json j = nlohmann::json::object();
  for (size_t i = 0; i < shares.size(); ++i) j[ThresholdLabel(thresholds[i])] = shares[i];
  return j;
}

nlohmann::json ScoreJson(const DepthMapScore& score, const DepthMapEvalOptions& options) {
  nlohmann::json j = {{"view", score.name},
                      {"ground_truth_pixels", score.num_ground_truth},
                      {"predicted_pixels", score.num_predicted},
                      {"abs_rel", score.abs_rel},
                      {"within", SharesByThreshold(score.within, options.relative_thresholds)}};
  if (!score.confident_within.empty()) {
    j["confident_pixels"] = score.num_confident;
    j["confident_within"] = SharesByThreshold(score.confident_within, options.relative_thresholds);
  }
  return j;
}

// The table rows: every view, then the pooled row.
std::vector<const DepthMapScore*> ReportRows(const DepthMapEvalReport& report) {
  std::vector<const DepthMapScore*> rows;
  for (const DepthMapScore& v : report.views) rows.push_back(&v);
  rows.push_back(&report.pooled);
  return rows;
}

// Map files of a folder (PFM or COLMAP .bin), sorted by name.
std::vector<std::string> ListDepthMaps(const std::string& dir) {
  if (!DirExists(dir)) THROW_DATA_ERROR(dir) << "ground-truth folder does not exist";
  std::vector<std::string> names;
  for (const auto& entry : std::filesystem::directory_iterator(dir)) {
    if (!entry.is_regular_file()) continue;
    const std::string ext = LowerExtension(entry.path().string());
    if (ext == ".pfm" || ext == ".bin") names.push_back(entry.path().filename().string());
  }
  std::sort(names.begin(), names.end());
  if (names.empty()) THROW_DATA_ERROR(dir) << "no depth maps (.pfm or .bin) in the ground-truth folder";
  return names;
}

}  // namespace

void DepthMapEvalOptions::Check() const {
  THROW_CHECK(!relative_thresholds.empty()) << "at least one relative threshold";
  for (double t : relative_thresholds) THROW_CHECK(t > 0 && t < 1) << "relative threshold " << t << " not in (0, 1)";
  THROW_CHECK(min_confidence >= 0 && min_confidence < 1) << "min_confidence " << min_confidence << " not in [0, 1)";
  THROW_CHECK_GT(error_clip_percent, 0);
}

DepthMapScore ScoreDepthMap(const std::string& name, const cv::Mat& prediction, const cv::Mat& ground_truth,
                            const cv::Mat& confidence, const DepthMapEvalOptions& options, cv::Mat* error_map) {
  options.Check();
  THROW_CHECK(ground_truth.type() == CV_32FC1 && prediction.type() == CV_32FC1) << name << ": float maps expected";
  const cv::Mat pred = ToGroundTruthSize(prediction, ground_truth.size());
  const bool with_confidence = options.min_confidence > 0;
  THROW_CHECK(!with_confidence || !confidence.empty()) << name << ": min_confidence needs a confidence map";
  const cv::Mat conf = with_confidence ? ToGroundTruthSize(confidence, ground_truth.size()) : cv::Mat();
  THROW_CHECK(conf.empty() || conf.type() == CV_32FC1) << name << ": float confidence map expected";
  const size_t num_thresholds = options.relative_thresholds.size();
  DepthMapScore score;
  score.name = name;
  score.within.assign(num_thresholds, 0);
  if (with_confidence) score.confident_within.assign(num_thresholds, 0);
  if (error_map != nullptr) error_map->create(ground_truth.size(), CV_32FC1);
  double sum_abs_rel = 0;
  for (int y = 0; y < ground_truth.rows; ++y) {
    for (int x = 0; x < ground_truth.cols; ++x) {
      const float gt = ground_truth.at<float>(y, x);
      const float z = pred.at<float>(y, x);
      float rel = std::numeric_limits<float>::quiet_NaN();
      if (std::isfinite(gt) && gt > 0) {
        const bool predicted = std::isfinite(z) && z > 0;
        rel = predicted ? std::abs(z - gt) / gt : std::numeric_limits<float>::infinity();
        const bool confident = with_confidence && conf.at<float>(y, x) > options.min_confidence;
        ++score.num_ground_truth;
        score.num_predicted += predicted;
        score.num_confident += confident;
        sum_abs_rel += predicted ? rel : 1.0;
        for (size_t i = 0; i < num_thresholds; ++i) {
          const bool ok = rel < options.relative_thresholds[i];
          score.within[i] += ok;
          if (confident) score.confident_within[i] += ok;
        }
      }
      if (error_map != nullptr) error_map->at<float>(y, x) = rel;
    }
  }
  // The sums become shares.
  const double n = std::max<size_t>(score.num_ground_truth, 1);
  score.abs_rel = sum_abs_rel / n;
  for (double& w : score.within) w /= n;
  for (double& w : score.confident_within) w /= std::max<size_t>(score.num_confident, 1);
  return score;
}

DepthMapScore PoolDepthMapScores(const std::vector<DepthMapScore>& views) {
  DepthMapScore pooled;
  pooled.name = "pooled";
  if (views.empty()) return pooled;
  pooled.within.assign(views[0].within.size(), 0);
  pooled.confident_within.assign(views[0].confident_within.size(), 0);
  double sum_abs_rel = 0;
  for (const DepthMapScore& v : views) {
    pooled.num_ground_truth += v.num_ground_truth;
    pooled.num_predicted += v.num_predicted;
    pooled.num_confident += v.num_confident;
    sum_abs_rel += v.abs_rel * v.num_ground_truth;
    for (size_t i = 0; i < pooled.within.size(); ++i) pooled.within[i] += v.within[i] * v.num_ground_truth;
    for (size_t i = 0; i < pooled.confident_within.size(); ++i) {
      pooled.confident_within[i] += v.confident_within[i] * v.num_confident;
    }
  }
  const double n = std::max<size_t>(pooled.num_ground_truth, 1);
  pooled.abs_rel = sum_abs_rel / n;
  for (double& w : pooled.within) w /= n;
  for (double& w : pooled.confident_within) w /= std::max<size_t>(pooled.num_confident, 1);
  return pooled;
}

DepthMapEvalReport EvaluateDepthMapFolders(const std::string& prediction_dir, const std::string& ground_truth_dir,
                                           const std::string& confidence_dir, const DepthMapEvalOptions& options,
                                           const std::string& out_dir) {
  options.Check();
  THROW_CHECK(options.min_confidence == 0 || !confidence_dir.empty()) << "min_confidence needs a confidence folder";
  DepthMapEvalReport report;
  report.prediction_dir = prediction_dir;
  report.ground_truth_dir = ground_truth_dir;
  report.confidence_dir = confidence_dir;
  report.options = options;
  const std::vector<std::string> names = ListDepthMaps(ground_truth_dir);
  const bool write_maps = !out_dir.empty() && options.write_maps;
  if (write_maps) CreateDirs(JoinPath(out_dir, "error"));
  ProgressReporter progress("depth maps", static_cast<int>(names.size()));
  for (const std::string& file : names) {
    const std::string pred_path = JoinPath(prediction_dir, file);
    if (!FileExists(pred_path)) THROW_DATA_ERROR(pred_path) << "missing prediction (the ground truth has this view)";
    const cv::Mat ground_truth = io::ReadFloatMap(JoinPath(ground_truth_dir, file));
    const cv::Mat prediction = io::ReadFloatMap(pred_path);
    cv::Mat confidence;
    if (options.min_confidence > 0) confidence = io::ReadFloatMap(JoinPath(confidence_dir, file));
    const std::string name = std::filesystem::path(file).stem().string();
    cv::Mat error;
    report.views.push_back(ScoreDepthMap(name, prediction, ground_truth, confidence, options, write_maps ? &error : nullptr));
    if (write_maps) {
      // In percent, on the stereo error colours (NaN black, saturated at the clip).
      io::WriteImageRgb(JoinPath(out_dir, "error/" + name + ".png"),
                        ColorizeStereoError(error * 100.0f, options.error_clip_percent));
    }
    progress.Step(name);
  }
  report.pooled = PoolDepthMapScores(report.views);
  if (!out_dir.empty()) WriteDepthMapReport(report, out_dir);
  return report;
}

std::string DepthMapReportMarkdown(const DepthMapEvalReport& report) {
  const DepthMapEvalOptions& o = report.options;
  std::ostringstream md;
  md << "# Depth maps against ground truth\n\n"
     << "Predictions " << report.prediction_dir << ", ground truth " << report.ground_truth_dir
     << ". Pixels with ground truth; abs-rel = mean |z - z_gt| / z_gt (1 where nothing is predicted); within t = "
        "share of them with a relative error below t.";
  if (o.min_confidence > 0) {
    md << " kept = share with confidence > " << o.min_confidence << " (" << report.confidence_dir
       << "); kept within t = share of the kept ones.";
  }
  md << "\n\n| view | pixels | predicted % | abs-rel |";
  for (double t : o.relative_thresholds) md << " within " << ThresholdLabel(t) << " |";
  if (o.min_confidence > 0) {
    md << " kept % |";
    for (double t : o.relative_thresholds) md << " kept within " << ThresholdLabel(t) << " |";
  }
  md << "\n|---|---|---|---|";
  const size_t columns = o.relative_thresholds.size() * (o.min_confidence > 0 ? 2 : 1) + (o.min_confidence > 0);
  for (size_t i = 0; i < columns; ++i) md << "---|";
  md << "\n";
  for (const DepthMapScore* s : ReportRows(report)) {
    const double n = std::max<size_t>(s->num_ground_truth, 1);
    md << "| " << (s == &report.pooled ? "**pooled**" : s->name) << " | " << s->num_ground_truth << " | "
       << Percent(s->num_predicted / n) << " | " << std::fixed << std::setprecision(4) << s->abs_rel << " |";
    for (double w : s->within) md << " " << Percent(w) << " |";
    if (o.min_confidence > 0) {
      md << " " << Percent(s->num_confident / n) << " |";
      for (double w : s->confident_within) md << " " << Percent(w) << " |";
    }
    md << "\n";
  }
  return md.str();
}

void WriteDepthMapReport(const DepthMapEvalReport& report, const std::string& out_dir) {
  CreateDirs(out_dir);
  const DepthMapEvalOptions& o = report.options;
  std::ostringstream csv;
  csv << "view,pixels,predicted,abs_rel";
  for (double t : o.relative_thresholds) csv << ",within_" << t;
  if (o.min_confidence > 0) {
    csv << ",kept";
    for (double t : o.relative_thresholds) csv << ",kept_within_" << t;
  }
  csv << "\n" << std::setprecision(6);
  nlohmann::json views = nlohmann::json::array();
  for (const DepthMapScore* s : ReportRows(report)) {
    csv << s->name << "," << s->num_ground_truth << "," << s->num_predicted << "," << s->abs_rel;
    for (double w : s->within) csv << "," << w;
    if (o.min_confidence > 0) {
      csv << "," << s->num_confident;
      for (double w : s->confident_within) csv << "," << w;
    }
    csv << "\n";
    if (s != &report.pooled) views.push_back(ScoreJson(*s, o));
  }
  nlohmann::json j = {{"prediction_dir", report.prediction_dir},
                      {"ground_truth_dir", report.ground_truth_dir},
                      {"relative_thresholds", o.relative_thresholds},
                      {"views", views},
                      {"pooled", ScoreJson(report.pooled, o)}};
  if (o.min_confidence > 0) {
    j["confidence_dir"] = report.confidence_dir;
    j["min_confidence"] = o.min_confidence;
  }
  const std::string md = DepthMapReportMarkdown(report), csv_text = csv.str(), json = j.dump(2) + "\n";
  WriteFileAtomically(JoinPath(out_dir, "depth_eval.md"), [&](std::ostream& out) { out << md; }, false);
  WriteFileAtomically(JoinPath(out_dir, "depth_eval.csv"), [&](std::ostream& out) { out << csv_text; }, false);
  WriteFileAtomically(JoinPath(out_dir, "depth_eval.json"), [&](std::ostream& out) { out << json; }, false);
}

}  // namespace igev::eval
