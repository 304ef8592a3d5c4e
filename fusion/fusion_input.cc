#include "fusion/fusion_input.h"

#include <cstdio>
#include <set>

#include "io/base/check.h"
#include "io/base/file_util.h"
#include "io/base/logging.h"

namespace igev::fusion {
namespace {

std::string FormatId(const std::string& pattern, int id) {
  char buf[512];
  const int n = std::snprintf(buf, sizeof(buf), pattern.c_str(), id);
  THROW_CHECK(n > 0 && n < static_cast<int>(sizeof(buf))) << "bad file pattern '" << pattern << "'";
  return buf;
}

}  // namespace

bool DtuLayoutOptions::Check() const {
  THROW_CHECK(!scan_dir.empty()) << "DTU layout: scan_dir is empty";
  THROW_CHECK(!depth_dir.empty()) << "DTU layout: depth_dir is empty";
  THROW_CHECK(depth_pattern.find('%') != std::string::npos) << "depth_pattern needs a %d field";
  return true;
}

FusionInput BuildFusionInputFromDtu(const DtuLayoutOptions& options) {
  THROW_CHECK(options.Check());
  if (!DirExists(options.scan_dir)) THROW_DATA_ERROR(options.scan_dir) << "scan directory does not exist";
  if (!DirExists(options.depth_dir)) THROW_DATA_ERROR(options.depth_dir) << "depth directory does not exist";
  const std::vector<io::ViewPair> pairs = io::ReadPairFile(JoinPath(options.scan_dir, "pair.txt"));

  std::vector<int> ids;
  std::set<int> seen;
  for (const io::ViewPair& pair : pairs) {
    if (seen.insert(pair.ref_id).second) ids.push_back(pair.ref_id);
  }
  for (const io::ViewPair& pair : pairs) {
    for (const auto& [src, score] : pair.sources) {
      if (seen.insert(src).second) ids.push_back(src);
    }
  }

  FusionInput input;
  for (int id : ids) {
    FusionView view;
    view.id = id;
    view.name = FormatId("%08d", id);
    view.camera = io::ReadMvsnetCamera(io::FindMvsnetCameraPath(options.scan_dir, id));
    // The authors open images/%08d.jpg; .png is accepted too. A missing image is reported by fusion.
    const std::string images = JoinPath(options.scan_dir, "images");
    view.image_path = JoinPath(images, view.name + ".jpg");
    if (!FileExists(view.image_path) && FileExists(JoinPath(images, view.name + ".png"))) {
      view.image_path = JoinPath(images, view.name + ".png");
    }
    view.depth_path = JoinPath(options.depth_dir, FormatId(options.depth_pattern, id));
    if (!options.confidence_dir.empty()) {
      view.confidence_path = JoinPath(options.confidence_dir, FormatId(options.depth_pattern, id));
    }
    input.views.push_back(std::move(view));
  }
  // Source lists: only the ref lines of pair.txt carry them (a view listed twice keeps the first).
  std::set<int> assigned;
  for (const io::ViewPair& pair : pairs) {
    if (!assigned.insert(pair.ref_id).second) {
      LOG_WARNING << JoinPath(options.scan_dir, "pair.txt") << ": view " << pair.ref_id
                  << " is listed twice; using its first entry";
      continue;
    }
    for (FusionView& view : input.views) {
      if (view.id != pair.ref_id) continue;
      for (const auto& [src, score] : pair.sources) view.source_ids.push_back(src);
    }
  }
  return input;
}

}  // namespace igev::fusion
