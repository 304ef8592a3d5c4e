#include "eval/multiview_eval.h"

#include <algorithm>
#include <cmath>
#include <iomanip>
#include <limits>
#include <sstream>

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include "io/base/check.h"
#include "io/base/file_util.h"
#include "io/base/logging.h"
#include "io/base/progress.h"
#include "io/depth_io.h"
#include "io/image_io.h"

namespace igev::eval {
namespace {

std::string Cell(double v, int digits) {
  if (!std::isfinite(v)) return std::isnan(v) ? "-" : "inf";
  std::ostringstream out;
  out << std::fixed << std::setprecision(digits) << v;
  return out.str();
}

nlohmann::json Number(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); }

cv::Mat Mirrored(const cv::Mat& image) {
  cv::Mat out;
  cv::flip(image, out, 1);
  return out;
}

float MaxPositive(const cv::Mat& m) {
  double lo = 0, hi = 0;
  cv::minMaxLoc(m, &lo, &hi, nullptr, nullptr, m > 0);
  return hi > 0 ? static_cast<float>(hi) : 1.0f;
}

// Ground truth > 0, and the mask file's non-zero pixels when one is given.
cv::Mat EvaluationMask(const io::MultiBaselineSet& set, const std::string& mask_path) {
  cv::Mat mask = set.disparity > 0;
  if (!mask_path.empty()) {
    const cv::Mat user = io::ReadImageGray(mask_path);
    if (user.size() != set.image_size) {
      THROW_DATA_ERROR(mask_path) << "is " << user.cols << "x" << user.rows << " but the set " << set.name << " is "
                                  << set.image_size.width << "x" << set.image_size.height;
    }
    mask &= user > 0;
  }
  return mask;
}

}  // namespace

NearestPairMethod::NearestPairMethod(StereoMethod* stereo, std::string label)
    : stereo_(stereo), label_(std::move(label)) {
  THROW_CHECK(stereo_ != nullptr) << "NearestPairMethod: no stereo method";
}

std::string NearestPairMethod::description() const {
  return stereo_->description() + ", on the reference and its nearest neighbour (one step)";
}

cv::Mat NearestPairMethod::Compute(const io::MultiBaselineSet& set, const MultiViewContext& context) {
  const int ref = set.reference;
  const bool has_right = ref + 1 < static_cast<int>(set.view_paths.size());
  const cv::Mat reference = io::ReadImageRgb(set.view_paths[ref]);
  const cv::Mat neighbour = io::ReadImageRgb(set.view_paths[has_right ? ref + 1 : ref - 1]);
  io::StereoSampleInfo info;
  info.name = set.name;
  info.left_path = set.view_paths[ref];
  info.right_path = set.view_paths[has_right ? ref + 1 : ref - 1];
  info.max_disparity = context.max_disparity;
  if (has_right) return stereo_->Compute(reference, neighbour, info);
  return Mirrored(stereo_->Compute(Mirrored(reference), Mirrored(neighbour), info));
}

void MultiViewEvalOptions::Check() const {
  THROW_CHECK(!sets.empty()) << "no multi-view set given";
  THROW_CHECK(mask_path.empty() || sets.size() == 1) << "an evaluation mask applies to one set only";
  THROW_CHECK(context.focal > 0) << "focal length must be > 0, got " << context.focal;
  THROW_CHECK(context.min_disparity > 0 && context.max_disparity > context.min_disparity)
      << "disparity range must satisfy 0 < min < max, got " << context.min_disparity << " .. " << context.max_disparity;
  THROW_CHECK(error_clip_px > 0) << "error_clip_px must be > 0";
}

double DepthAbsRel(const cv::Mat& pred, const cv::Mat& gt, const cv::Mat& mask) {
  THROW_CHECK(pred.type() == CV_32FC1 && gt.type() == CV_32FC1 && pred.size() == gt.size())
      << "DepthAbsRel: expects two CV_32FC1 maps of one size";
  THROW_CHECK(mask.empty() || (mask.type() == CV_8UC1 && mask.size() == gt.size())) << "DepthAbsRel: bad mask";
  double sum = 0;
  int64_t n = 0;
  for (int y = 0; y < gt.rows; ++y) {
    const float* p = pred.ptr<float>(y);
    const float* g = gt.ptr<float>(y);
    const uint8_t* m = mask.empty() ? nullptr : mask.ptr<uint8_t>(y);
    for (int x = 0; x < gt.cols; ++x) {
      if ((m && !m[x]) || !(g[x] > 0) || !std::isfinite(g[x])) continue;
      // z = f / d, so |z - z_gt| / z_gt = |d_gt / d - 1|; no positive prediction = no depth = 1.
      sum += (std::isfinite(p[x]) && p[x] > 0) ? std::abs(static_cast<double>(g[x]) / p[x] - 1.0) : 1.0;
      ++n;
    }
  }
  return n > 0 ? sum / n : std::numeric_limits<double>::quiet_NaN();
}

MultiViewEvalReport RunMultiViewEval(const MultiViewEvalOptions& options, const std::vector<MultiViewMethod*>& methods) {
  options.Check();
  THROW_CHECK(!methods.empty()) << "no method to evaluate";
  MultiViewEvalReport report;
  report.context = options.context;
  report.mask_path = options.mask_path;
  for (MultiViewMethod* m : methods) report.method_descriptions.push_back(m->name() + ": " + m->description());
  StereoMetricsOptions metrics;
  metrics.max_gt_disparity = 0;  // per-step disparities are small; no benchmark cap applies
  LogHeading("Multi-view depth evaluation: " + std::to_string(options.sets.size()) + " set(s)");
  for (const std::string& line : report.method_descriptions) LOG_INFO << line;
  ProgressReporter progress("set x method", static_cast<int>(options.sets.size() * methods.size()));
  for (const std::string& dir : options.sets) {
    const io::MultiBaselineSet set = io::ReadMultiBaselineSet(dir, options.set_options);
    const cv::Mat mask = EvaluationMask(set, options.mask_path);
    MultiViewSetInfo info;
    info.name = set.name;
    info.layout = set.layout;
    info.gt_path = set.gt_path;
    info.num_views = static_cast<int>(set.view_paths.size());
    info.reference = set.reference;
    info.width = set.image_size.width;
    info.height = set.image_size.height;
    info.evaluated_pixels = cv::countNonZero(mask);
    report.sets.push_back(info);
    const std::string set_dir = options.out_dir.empty() ? "" : JoinPath(options.out_dir, set.name);
    const bool maps = options.write_maps && !set_dir.empty();
    const float preview_hi = MaxPositive(set.disparity);
    if (maps) {
      CreateDirs(set_dir);
      io::WriteImageRgb(JoinPath(set_dir, "gt_disp.png"), io::ColorizeMap(set.disparity, 0, preview_hi));
    }
    for (MultiViewMethod* method : methods) {
      MultiViewResult result;
      result.set = set.name;
      result.method = method->name();
      MultiViewContext context = options.context;
      if (!set_dir.empty()) context.work_dir = JoinPath(JoinPath(set_dir, "work"), method->name());
      try {
        Timer timer;
        const cv::Mat pred = method->Compute(set, context);
        result.seconds = timer.ElapsedSeconds();
        THROW_CHECK(pred.type() == CV_32FC1 && pred.size() == set.image_size)
            << method->name() << " returned a " << pred.cols << "x" << pred.rows << " map of type " << pred.type()
            << ", expected CV_32FC1 " << set.image_size.width << "x" << set.image_size.height;
        cv::Mat gt = set.disparity.clone();
        gt.setTo(std::numeric_limits<float>::quiet_NaN(), set.disparity <= 0);
        result.counts = ComputeStereoErrors(pred, gt, mask, metrics);
        result.abs_rel = DepthAbsRel(pred, set.disparity, mask);
        result.ok = true;
        if (maps) {
          const std::string base = JoinPath(set_dir, method->name());
          io::WritePfm(base + "_disp.pfm", pred);
          io::WriteImageRgb(base + "_disp.png", io::ColorizeMap(pred, 0, preview_hi, /*invalid_nonpositive=*/false));
          const cv::Mat error = StereoErrorMap(pred, gt, mask, metrics);
          io::WriteImageRgb(base + "_error.png", ColorizeStereoError(error, options.error_clip_px));
        }
        const StereoMetricValues v = ToValues(result.counts);
        progress.Step(set.name + " " + method->name() + ": bad-2 " + Cell(v.bad[1], 2) + "%, EPE " + Cell(v.epe, 3) +
                      " px, abs-rel " + Cell(result.abs_rel, 4));
      } catch (const std::exception& e) {
        result.error = e.what();
        ++report.num_failed;
        LOG_ERROR << set.name << " " << method->name() << " failed: " << e.what();
        progress.Step(set.name + " " + method->name() + ": failed");
      }
      report.results.push_back(result);
    }
  }
  if (!options.out_dir.empty()) WriteMultiViewReport(report, options.out_dir);
  return report;
}

std::string MultiViewReportMarkdown(const MultiViewEvalReport& report) {
  std::ostringstream md;
  const MultiViewContext& c = report.context;
  md << "# Multi-view depth on rectified multi-baseline sets\n\n"
     << "Disparity per view step of the reference view (focal " << c.focal << " px, baseline 1 per step, depth range "
     << Cell(c.focal / c.max_disparity, 2) << " .. " << Cell(c.focal / c.min_disparity, 2) << " = "
     << c.min_disparity << " .. " << c.max_disparity << " px a step), on pixels with ground truth"
     << (report.mask_path.empty() ? "" : " inside " + report.mask_path)
     << ". abs-rel: |z - z_gt| / z_gt of depth z = focal / d.\n\n"
     << "| set | views | ref | pixels | method | bad-1 % | bad-2 % | bad-3 % | EPE px | abs-rel | s |\n"
     << "|---|---|---|---|---|---|---|---|---|---|---|\n";
  size_t r = 0;
  for (const MultiViewSetInfo& set : report.sets) {
    for (; r < report.results.size() && report.results[r].set == set.name; ++r) {
      const MultiViewResult& res = report.results[r];
      md << "| " << set.name << " | " << set.num_views << " | " << set.reference << " | " << set.evaluated_pixels
         << " | " << res.method << " | ";
      if (!res.ok) {
        std::string why = res.error;
        std::replace(why.begin(), why.end(), '\n', ' ');
        std::replace(why.begin(), why.end(), '|', '/');
        md << "failed: " << why << " | | | | | |\n";
        continue;
      }
      const StereoMetricValues v = ToValues(res.counts);
      md << Cell(v.bad[0], 2) << " | " << Cell(v.bad[1], 2) << " | " << Cell(v.bad[2], 2) << " | " << Cell(v.epe, 3)
         << " | " << Cell(res.abs_rel, 4) << " | " << Cell(res.seconds, 1) << " |\n";
    }
  }
  md << "\n## Methods\n\n";
  for (const std::string& line : report.method_descriptions) md << "- " << line << "\n";
  return md.str();
}

std::string MultiViewReportCsv(const MultiViewEvalReport& report) {
  std::ostringstream csv;
  csv << "set,method,views,reference,pixels,bad1,bad2,bad3,bad4,epe,abs_rel,seconds,status\n";
  for (const MultiViewResult& r : report.results) {
    const auto set = std::find_if(report.sets.begin(), report.sets.end(),
                                  [&](const MultiViewSetInfo& s) { return s.name == r.set; });
    csv << r.set << "," << r.method << "," << set->num_views << "," << set->reference << ",";
    if (!r.ok) {
      std::string why = r.error;
      std::replace(why.begin(), why.end(), '"', '\'');
      std::replace(why.begin(), why.end(), '\n', ' ');
      csv << ",,,,,,,,\"failed: " << why << "\"\n";
      continue;
    }
    const StereoMetricValues v = ToValues(r.counts);
    csv << v.num_pixels;
    for (double b : v.bad) csv << "," << std::setprecision(8) << b;
    csv << "," << v.epe << "," << r.abs_rel << "," << r.seconds << ",ok\n";
  }
  return csv.str();
}

std::string MultiViewReportJson(const MultiViewEvalReport& report) {
  nlohmann::json j;
  const MultiViewContext& c = report.context;
  j["cameras"] = {{"focal", c.focal}, {"baseline_per_step", 1.0},
                  {"min_disparity", c.min_disparity}, {"max_disparity", c.max_disparity},
                  {"depth_min", c.focal / c.max_disparity}, {"depth_max", c.focal / c.min_disparity}};
  j["mask"] = report.mask_path;
  nlohmann::json sets = nlohmann::json::array();
  for (const MultiViewSetInfo& s : report.sets) {
    sets.push_back({{"name", s.name}, {"layout", s.layout}, {"ground_truth", s.gt_path}, {"views", s.num_views},
                    {"reference", s.reference}, {"width", s.width}, {"height", s.height},
                    {"evaluated_pixels", s.evaluated_pixels}});
  }
  j["sets"] = sets;
  nlohmann::json results = nlohmann::json::array();
  for (const MultiViewResult& r : report.results) {
    nlohmann::json e = {{"set", r.set}, {"method", r.method}, {"ok", r.ok}};
    if (!r.ok) {
      e["error"] = r.error;
    } else {
      const StereoMetricValues v = ToValues(r.counts);
      e["pixels"] = v.num_pixels;
      e["bad1"] = Number(v.bad[0]);
      e["bad2"] = Number(v.bad[1]);
      e["bad3"] = Number(v.bad[2]);
      e["bad4"] = Number(v.bad[3]);
      e["epe"] = Number(v.epe);
      e["abs_rel"] = Number(r.abs_rel);
      e["seconds"] = r.seconds;
    }
    results.push_back(e);
  }
  j["results"] = results;
  j["methods"] = report.method_descriptions;
  j["num_failed"] = report.num_failed;
  return j.dump(2) + "\n";
}

void WriteMultiViewReport(const MultiViewEvalReport& report, const std::string& out_dir) {
  CreateDirs(out_dir);
  const std::string md = MultiViewReportMarkdown(report), csv = MultiViewReportCsv(report),
                    json = MultiViewReportJson(report);
  WriteFileAtomically(JoinPath(out_dir, "mvs_eval.md"), [&](std::ostream& out) { out << md; }, false);
  WriteFileAtomically(JoinPath(out_dir, "mvs_eval.csv"), [&](std::ostream& out) { out << csv; }, false);
  WriteFileAtomically(JoinPath(out_dir, "mvs_eval.json"), [&](std::ostream& out) { out << json; }, false);
}

}  // namespace igev::eval
