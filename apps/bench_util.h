// Measurement helpers shared by the benchmark commands (no LibTorch).
#pragma once

#include <string>
#include <vector>

namespace igev::apps {

// Median of the values (the mean of the middle two for an even count; 0 for none).
double Median(std::vector<double> values);

// A figure of this process from /proc/self/status (e.g. "VmHWM", "VmRSS") in MiB; 0 where unavailable.
double ReadStatusMiB(const std::string& key);

// Resets VmHWM to the current RSS (Linux >= 4.0, /proc/self/clear_refs); false where not permitted.
bool ResetPeakRss();

// What a child process used, measured by its parent (so that work done before it, such as
// generating the inputs, is not counted).
struct ChildUsage {
  double wall_seconds = 0;
  double cpu_seconds = 0;   // user + system time of the child (all its threads)
  double peak_rss_mib = 0;  // its peak resident set (wait4's ru_maxrss)
  int status = -1;          // its exit status; -1 when it did not exit normally
};

// Runs this executable (/proc/self/exe) with `args` (args[0] is its argv[0]) and waits for it.
ChildUsage RunSelfAsChild(const std::vector<std::string>& args);

}  // namespace igev::apps
