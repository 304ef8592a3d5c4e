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
  // Images are not required here: a missing one is reported by fusion.
  const io::MvsnetScan scan = io::ReadMvsnetScan(options.scan_dir, /*require_images=*/false);
  const std::vector<io::ViewPair>& pairs = scan.pairs;
  FusionInput input;
  for (const io::MvsnetScanView& scan_view : scan.views) {
    FusionView view;
    view.id = scan_view.id;
    view.name = scan_view.name;
    view.camera = scan_view.camera;
    view.image_path = scan_view.image_path;
    view.depth_path = JoinPath(options.depth_dir, FormatId(options.depth_pattern, view.id));
    if (!options.confidence_dir.empty()) {
      view.confidence_path = JoinPath(options.confidence_dir, FormatId(options.depth_pattern, view.id));
    }
    input.views.push_back(std::move(view));
  }
  // Source lists: only the ref lines of pair.txt carry them (a view listed twice keeps the first).
  std::set<int> assigned;
  for (const io::ViewPair& pair : pairs) {
    if (!assigned.insert(pair.ref_id).second) {
      LOG_WARNING << scan.pair_path << ": view " << pair.ref_id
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
