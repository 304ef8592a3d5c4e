#include "io/base/progress.h"

#include <time.h>

#include <cmath>
#include <cstdio>

#include "io/base/logging.h"

namespace igev {

double ProcessCpuSeconds() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

void WallCpuTimer::Restart() {
  wall_.Restart();
  cpu_start_ = ProcessCpuSeconds();
}

std::string WallCpuTimer::Format() const {
  return FormatDuration(WallSeconds()) + " (CPU " + FormatDuration(CpuSeconds()) + ")";
}

std::string FormatDuration(double seconds) {
  char buf[32];
  if (!std::isfinite(seconds) || seconds < 0) return "?";
  if (seconds < 60) {
    std::snprintf(buf, sizeof(buf), "%.1fs", seconds);
  } else if (seconds < 3600) {
    std::snprintf(buf, sizeof(buf), "%dm%02ds", static_cast<int>(seconds) / 60, static_cast<int>(seconds) % 60);
  } else {
    std::snprintf(buf, sizeof(buf), "%dh%02dm", static_cast<int>(seconds) / 3600,
                  (static_cast<int>(seconds) % 3600) / 60);
  }
  return buf;
}

ProgressReporter::ProgressReporter(std::string task, int total) : task_(std::move(task)), total_(total) {}

void ProgressReporter::Step(const std::string& label) {
  const double step_seconds = step_timer_.ElapsedSeconds();
  step_timer_.Restart();
  ++done_;
  ++timed_;
  timed_seconds_ += step_seconds;
  const double eta = timed_seconds_ / timed_ * (total_ - done_);
  LOG_INFO << task_ << " " << done_ << "/" << total_ << " ("
           << (total_ > 0 ? 100 * done_ / total_ : 100) << "%) " << label << (label.empty() ? "" : " ")
           << FormatDuration(step_seconds) << ", ETA " << FormatDuration(eta);
}

void ProgressReporter::Skip(const std::string& label, const std::string& why) {
  step_timer_.Restart();
  ++done_;
  LOG_INFO << task_ << " " << done_ << "/" << total_ << " " << label << " skipped (" << why << ")";
}

}  // namespace igev
