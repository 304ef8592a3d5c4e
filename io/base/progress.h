// Progress reporting for long loops: "depth 3/23 (13%) DSC_5285.jpg 4.1 s, ETA 1m22s".
#pragma once

#include <chrono>
#include <string>

namespace igev {

// Wall-clock timer.
class Timer {
 public:
  Timer() { Restart(); }
  void Restart() { start_ = std::chrono::steady_clock::now(); }
  double ElapsedSeconds() const {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  }

 private:
  std::chrono::steady_clock::time_point start_;
};

// CPU seconds of this process, all threads (CLOCK_PROCESS_CPUTIME_ID).
double ProcessCpuSeconds();

// Wall-clock and process CPU time together: how well a stage uses its threads, and how much a busy
// machine slows it.
class WallCpuTimer {
 public:
  WallCpuTimer() { Restart(); }
  void Restart();
  double WallSeconds() const { return wall_.ElapsedSeconds(); }
  double CpuSeconds() const { return ProcessCpuSeconds() - cpu_start_; }
  // "1.2s (CPU 2.3s)".
  std::string Format() const;

 private:
  Timer wall_;
  double cpu_start_ = 0;
};

// Formats seconds as "1h02m", "3m05s" or "4.2s".
std::string FormatDuration(double seconds);

// Logs one line per step with the step's time and an ETA from the mean time per completed step.
class ProgressReporter {
 public:
  ProgressReporter(std::string task, int total);
  // Call after finishing a step; `label` names the item (a view, a pair, a scan).
  void Step(const std::string& label = "");
  // Counts a step as skipped (e.g. resumed output); it does not enter the ETA estimate.
  void Skip(const std::string& label, const std::string& why);
  int done() const { return done_; }

 private:
  std::string task_;
  int total_;
  int done_ = 0;
  int timed_ = 0;
  double timed_seconds_ = 0;
  Timer total_timer_;
  Timer step_timer_;
};

}  // namespace igev
