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

}  // namespace igev::apps
