// Small helpers shared by the data-set writers (not part of the public API).
#pragma once

#include <string>

#include "io/mvsnet_io.h"
#include "synthetic/camera.h"

namespace igev::synthetic::internal {

// printf-style formatting of one integer into a path component, e.g. Format("rect_%03d", 3).
std::string Format(const char* pattern, int value);
std::string Format(const char* pattern, int a, int b);

// The MVSNet camera of `camera` with K rows 0-1 multiplied by `intrinsics_scale` and the depth line
// "depth_min depth_max".
io::MvsnetCamera ToMvsnetCamera(const PinholeCamera& camera, double intrinsics_scale, double depth_min,
                                double depth_max);

// Completion markers: <output_dir>/.synth_done/<name> is written after everything else of an item, so
// an interrupted run redoes only unfinished items.
bool IsDone(const std::string& output_dir, const std::string& name);
void MarkDone(const std::string& output_dir, const std::string& name);

// Sorted names of all finished items whose names start with `prefix`.
std::vector<std::string> DoneItems(const std::string& output_dir, const std::string& prefix);

}  // namespace igev::synthetic::internal
