#include "training/train_log.h"

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iomanip>
#include <sstream>
#include <string>

#include "io/base/file_util.h"
#include "io/base/logging.h"

namespace igev::training {
namespace {

std::vector<std::vector<double>> ReadCsv(const std::string& path) {
  std::vector<std::vector<double>> rows;
  if (!FileExists(path)) return rows;
  std::ifstream in(path);
  std::string line;
  std::getline(in, line);  // header
  while (std::getline(in, line)) {
    std::vector<double> row;
    std::stringstream ss(line);
    std::string cell;
    bool ok = true;
    while (std::getline(ss, cell, ',')) {
      try {
        row.push_back(std::stod(cell));
      } catch (...) {
        ok = false;
      }
    }
    if (ok && !row.empty()) rows.push_back(row);
  }
  return rows;
}

}  // namespace

TrainLog::TrainLog(const std::string& dir, int64_t resume_step, std::string metric_name, std::string val_error,
                   std::string val_rate)
    : dir_(dir), metric_name_(std::move(metric_name)), val_error_(std::move(val_error)), val_rate_(std::move(val_rate)) {
  CreateDirs(dir_);
  for (const auto& r : ReadCsv(JoinPath(dir_, "log.csv"))) {
    if (r.size() < 7 || r[0] > resume_step) continue;
    steps_.push_back({static_cast<int64_t>(r[0]), r[1], r[2], r[3], r[4], r[5], r[6]});
  }
  for (const auto& r : ReadCsv(JoinPath(dir_, "val.csv"))) {
    if (r.size() < 4 || r[0] > resume_step) continue;
    vals_.push_back({static_cast<int64_t>(r[0]), r[1], r[2], r[3]});
  }
}

void TrainLog::Add(const StepRecord& r) { steps_.push_back(r); }
void TrainLog::Add(const ValRecord& r) { vals_.push_back(r); }

void TrainLog::Flush() const {
  WriteFileAtomically(JoinPath(dir_, "log.csv"), [&](std::ostream& out) {
    out << "step,loss," << metric_name_ << ",lr,grad_norm,seconds,elapsed\n" << std::setprecision(8);
    for (const StepRecord& r : steps_) {
      out << r.step << ',' << r.loss << ',' << r.metric << ',' << r.lr << ',' << r.grad_norm << ',' << r.seconds << ','
          << r.elapsed << '\n';
    }
  }, false);
  WriteFileAtomically(JoinPath(dir_, "val.csv"), [&](std::ostream& out) {
    out << "step," << val_error_ << ',' << val_rate_ << ",seconds\n" << std::setprecision(8);
    for (const ValRecord& r : vals_) out << r.step << ',' << r.error << ',' << r.rate << ',' << r.seconds << '\n';
  }, false);
  try {
    PlotCurves(JoinPath(dir_, "curves.png"), steps_, vals_, metric_name_, val_error_, val_rate_);
  } catch (const std::exception& e) {
    LOG_WARNING << "could not draw the training curves: " << e.what();
  }
}

namespace {

struct Panel {
  cv::Rect box;
  double x0, x1, y0, y1;
  bool log_y;
  double X(double x) const { return box.x + (x - x0) / std::max(x1 - x0, 1e-12) * box.width; }
  double Y(double y) const {
    const double v = log_y ? std::log10(std::max(y, 1e-12)) : y;
    return box.y + box.height - (v - y0) / std::max(y1 - y0, 1e-12) * box.height;
  }
};

std::string Num(double v) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), std::fabs(v) >= 1e4 || (std::fabs(v) < 1e-2 && v != 0) ? "%.2g" : "%.3g", v);
  return buf;
}

// Axes, ticks and curves of one panel; each series is (x, y) with a colour.
void DrawPanel(cv::Mat& img, const cv::Rect& box, const std::string& title,
               const std::vector<std::pair<std::vector<cv::Point2d>, cv::Scalar>>& series,
               const std::vector<std::pair<std::string, cv::Scalar>>& legend, bool log_y) {
  double x0 = 1e300, x1 = -1e300, y0 = 1e300, y1 = -1e300;
  for (const auto& [pts, col] : series) {
    for (const auto& p : pts) {
      if (!std::isfinite(p.y) || (log_y && p.y <= 0)) continue;
      const double v = log_y ? std::log10(p.y) : p.y;
      x0 = std::min(x0, p.x), x1 = std::max(x1, p.x), y0 = std::min(y0, v), y1 = std::max(y1, v);
    }
  }
  cv::rectangle(img, box, cv::Scalar(80, 80, 80), 1);
  cv::putText(img, title, {box.x, box.y - 8}, cv::FONT_HERSHEY_SIMPLEX, 0.5, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  if (x0 > x1) {
    cv::putText(img, "no data yet", {box.x + 10, box.y + 30}, cv::FONT_HERSHEY_SIMPLEX, 0.5, {0, 0, 0}, 1, cv::LINE_AA);
    return;
  }
  if (y1 - y0 < 1e-9) y0 -= 0.5, y1 += 0.5;
  if (x1 - x0 < 1e-9) x1 = x0 + 1;
  const double pad = 0.05 * (y1 - y0);
  Panel p{box, x0, x1, y0 - pad, y1 + pad, log_y};
  for (int k = 0; k <= 4; ++k) {
    const double v = p.y0 + (p.y1 - p.y0) * k / 4.0;
    const int y = static_cast<int>(box.y + box.height - box.height * k / 4.0);
    cv::line(img, {box.x, y}, {box.x + box.width, y}, cv::Scalar(225, 225, 225), 1);
    cv::putText(img, Num(log_y ? std::pow(10.0, v) : v), {4, y + 4}, cv::FONT_HERSHEY_SIMPLEX, 0.4, {0, 0, 0}, 1,
                cv::LINE_AA);
    // Steps as whole numbers ("1200", not %g's "1.2e+03"), centred on the tick; the last one ends at
    // the panel's edge so that it is not cut off.
    const double xv = x0 + (x1 - x0) * k / 4.0;
    const std::string label = std::to_string(std::llround(xv));
    const int width = cv::getTextSize(label, cv::FONT_HERSHEY_SIMPLEX, 0.4, 1, nullptr).width;
    const int x = k == 4 ? box.x + box.width - width : static_cast<int>(p.X(xv)) - width / 2;
    cv::putText(img, label, {x, box.y + box.height + 16}, cv::FONT_HERSHEY_SIMPLEX, 0.4, {0, 0, 0}, 1, cv::LINE_AA);
  }
  for (const auto& [pts, col] : series) {
    std::vector<cv::Point> poly;
    for (const auto& q : pts) {
      if (!std::isfinite(q.y) || (log_y && q.y <= 0)) continue;
      poly.emplace_back(static_cast<int>(std::lround(p.X(q.x))), static_cast<int>(std::lround(p.Y(q.y))));
    }
    if (poly.size() == 1) cv::circle(img, poly[0], 3, col, -1, cv::LINE_AA);
    if (poly.size() > 1) cv::polylines(img, poly, false, col, 1, cv::LINE_AA);
    if (pts.size() <= 60) {
      for (const auto& q : poly) cv::circle(img, q, 2, col, -1, cv::LINE_AA);
    }
  }
  int lx = box.x + box.width - 190;
  int ly = box.y + 16;
  for (const auto& [name, col] : legend) {
    cv::line(img, {lx, ly - 4}, {lx + 20, ly - 4}, col, 2, cv::LINE_AA);
    cv::putText(img, name, {lx + 26, ly}, cv::FONT_HERSHEY_SIMPLEX, 0.42, {0, 0, 0}, 1, cv::LINE_AA);
    ly += 16;
  }
}

}  // namespace

void PlotCurves(const std::string& path, const std::vector<StepRecord>& steps, const std::vector<ValRecord>& vals,
                const std::string& metric_name, const std::string& val_error, const std::string& val_rate) {
  const int width = 1000, height = 760;
  cv::Mat img(height, width, CV_8UC3, cv::Scalar(255, 255, 255));
  std::vector<cv::Point2d> loss, loss_smooth, metric, metric_smooth, va, vb;
  double ema = 0, ema_m = 0;
  // Smoothing over ~2% of the run (at least 10 steps).
  const double alpha = 1.0 / std::max(10.0, steps.size() / 50.0);
  for (size_t i = 0; i < steps.size(); ++i) {
    const StepRecord& r = steps[i];
    ema = i == 0 ? r.loss : ema + alpha * (r.loss - ema);
    ema_m = i == 0 ? r.metric : ema_m + alpha * (r.metric - ema_m);
    loss.emplace_back(r.step, r.loss);
    loss_smooth.emplace_back(r.step, ema);
    metric.emplace_back(r.step, r.metric);
    metric_smooth.emplace_back(r.step, ema_m);
  }
  for (const ValRecord& r : vals) {
    va.emplace_back(r.step, r.error);
    vb.emplace_back(r.step, r.rate);
  }
  const cv::Scalar light(230, 190, 150), dark(160, 60, 0), orange(0, 120, 230), green(40, 150, 40);
  const cv::Rect top(70, 30, width - 100, 180), mid(70, 270, width - 100, 180), bottom(70, 510, width - 100, 180);
  DrawPanel(img, top, "training loss (log scale)", {{loss, light}, {loss_smooth, dark}},
            {{"loss", light}, {"smoothed", dark}}, true);
  DrawPanel(img, mid, "training batch " + metric_name + " (log scale)", {{metric, light}, {metric_smooth, dark}},
            {{metric_name, light}, {"smoothed", dark}}, true);
  DrawPanel(img, bottom, "validation (held-out set)", {{va, orange}, {vb, green}}, {{val_error, orange}, {val_rate, green}},
            false);
  cv::putText(img, "step", {width / 2 - 15, height - 20}, cv::FONT_HERSHEY_SIMPLEX, 0.5, {0, 0, 0}, 1, cv::LINE_AA);
  WriteFileAtomicallyVia(path, [&](const std::string& tmp) {
    if (!cv::imwrite(tmp, img)) throw std::runtime_error("cv::imwrite failed for " + tmp);
  });
}

}  // namespace igev::training
