#include "synthetic/dataset_util.h"

#include <algorithm>
#include <cstdio>
#include <filesystem>

#include "io/base/file_util.h"

namespace igev::synthetic::internal {

std::string Format(const char* pattern, int value) {
  char buffer[256];
  std::snprintf(buffer, sizeof(buffer), pattern, value);
  return buffer;
}

std::string Format(const char* pattern, int a, int b) {
  char buffer[256];
  std::snprintf(buffer, sizeof(buffer), pattern, a, b);
  return buffer;
}

io::MvsnetCamera ToMvsnetCamera(const PinholeCamera& camera, double intrinsics_scale, double depth_min,
                                double depth_max) {
  io::MvsnetCamera cam;
  cam.extrinsic = camera.cam_from_world;
  cam.intrinsic = camera.K;
  cam.intrinsic.row(0) *= intrinsics_scale;
  cam.intrinsic.row(1) *= intrinsics_scale;
  cam.depth_tokens = {depth_min, depth_max};
  return cam;
}

bool IsDone(const std::string& output_dir, const std::string& name) {
  return FileExists(JoinPath(JoinPath(output_dir, ".synth_done"), name));
}

void MarkDone(const std::string& output_dir, const std::string& name) {
  const std::string dir = JoinPath(output_dir, ".synth_done");
  CreateDirs(dir);
  WriteFileAtomically(JoinPath(dir, name), [](std::ostream& out) { out << "done\n"; }, false);
}

std::vector<std::string> DoneItems(const std::string& output_dir, const std::string& prefix) {
  std::vector<std::string> names;
  const std::string dir = JoinPath(output_dir, ".synth_done");
  if (!DirExists(dir)) return names;
  for (const auto& entry : std::filesystem::directory_iterator(dir)) {
    const std::string name = entry.path().filename().string();
    if (name.rfind(prefix, 0) == 0 && name.find(".tmp.") == std::string::npos) names.push_back(name);
  }
  std::sort(names.begin(), names.end());
  return names;
}

}  // namespace igev::synthetic::internal
