// Output checker of the resume test (tests/resume/resume_test.sh) and the MPI test
// (tests/cluster/mpirun_test.sh).
//
//   igev_resume_check parse DIR [--no-tmp]   every file under DIR with a final name must parse with its
//                                            reader; with --no-tmp, a leftover "*.tmp.*" file is an error
//   igev_resume_check compare REF DIR        the same set of final files; data files (PFM, PNG, JPG,
//                                            COLMAP .bin, PLY, cam/pair .txt) byte-identical; JSON
//                                            identical once timing fields are removed
//     [--ignore KEY]...                      and once these keys are removed too
// Prints one line per problem; exit status 0 if none, 1 otherwise, 2 on bad usage.
#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <set>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "io/base/check.h"
#include "io/base/file_util.h"
#include "io/base/logging.h"
#include "io/colmap_model.h"
#include "io/depth_io.h"
#include "io/image_io.h"
#include "io/mvsnet_io.h"
#include "io/point_cloud.h"

namespace {

namespace fs = std::filesystem;
using namespace igev;

bool IsTemporary(const std::string& name) { return name.find(".tmp.") != std::string::npos; }

bool EndsWith(const std::string& s, const std::string& suffix) {
  return s.size() >= suffix.size() && s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

// Relative paths of every regular file under `dir`, sorted.
std::vector<std::string> ListFiles(const std::string& dir) {
  std::vector<std::string> files;
  for (const auto& entry : fs::recursive_directory_iterator(dir)) {
    if (entry.is_regular_file()) files.push_back(fs::relative(entry.path(), dir).string());
  }
  std::sort(files.begin(), files.end());
  return files;
}

// Parses one final file with the reader of its type; throws on failure. Returns false for a type
// the checker does not know (it is then only compared byte for byte).
bool ParseFile(const std::string& path) {
  const std::string name = fs::path(path).filename().string();
  const std::string ext = LowerExtension(path);
  if (ext == ".pfm") {
    THROW_CHECK(!io::ReadPfm(path).empty());
  } else if (ext == ".bin") {
    if (name == "cameras.bin") {
      io::ReadCamerasBinary(path);
    } else if (name == "images.bin") {
      io::ReadImagesBinary(path);
    } else if (name == "points3D.bin") {
      io::ReadPoints3DBinary(path);
    } else {
      THROW_CHECK(!io::ReadColmapArray(path).empty());
    }
  } else if (ext == ".png" || ext == ".jpg" || ext == ".jpeg") {
    THROW_CHECK(!io::ReadImageRgb(path).empty());
  } else if (ext == ".ply") {
    io::ReadPointCloudPly(path);
  } else if (EndsWith(name, "_cam.txt")) {
    io::ReadMvsnetCamera(path);
  } else if (name == "pair.txt") {
    io::ReadPairFile(path);
  } else if (ext == ".json") {
    std::ifstream in(path);
    (void)nlohmann::json::parse(in);
  } else {
    return false;
  }
  return true;
}

// Timing values differ between runs by nature; so does a view's status between a fresh run ("done")
// and a resumed one ("skipped (exists)"). Everything else must match.
// Keys given with --ignore (e.g. "cache": a job of several ranks loads more depth maps in all).
std::set<std::string> g_ignored_keys;

bool IsVolatileKey(const std::string& key) {
  if (g_ignored_keys.count(key)) return true;
  for (const char* word : {"second", "time", "elapsed", "duration", "status", "per_view_s", "wall"}) {
    if (key.find(word) != std::string::npos) return true;
  }
  return key == "s" || EndsWith(key, "_s") || EndsWith(key, "_ms");
}

void StripVolatile(nlohmann::json& j, std::set<std::string>* removed) {
  if (j.is_object()) {
    for (auto it = j.begin(); it != j.end();) {
      if (IsVolatileKey(it.key())) {
        removed->insert(it.key());
        it = j.erase(it);
      } else {
        StripVolatile(it.value(), removed);
        ++it;
      }
    }
  } else if (j.is_array()) {
    for (auto& item : j) StripVolatile(item, removed);
  }
}

int Parse(const std::string& dir, bool no_tmp) {
  int problems = 0, parsed = 0, others = 0, temporaries = 0;
  for (const std::string& rel : ListFiles(dir)) {
    const std::string path = JoinPath(dir, rel);
    if (IsTemporary(rel)) {
      ++temporaries;
      if (no_tmp) {
        std::printf("LEFTOVER temporary file %s\n", rel.c_str());
        ++problems;
      }
      continue;
    }
    try {
      if (ParseFile(path)) {
        ++parsed;
      } else {
        ++others;
      }
    } catch (const std::exception& e) {
      std::printf("UNPARSABLE final file %s: %s\n", rel.c_str(), e.what());
      ++problems;
    }
  }
  std::printf("parse %s: %d final files parsed, %d of unknown type, %d temporary, %d problems\n", dir.c_str(), parsed,
              others, temporaries, problems);
  return problems == 0 ? 0 : 1;
}

int Compare(const std::string& ref, const std::string& dir) {
  int problems = 0, identical = 0, json_equal = 0;
  std::set<std::string> removed;
  std::vector<std::string> ref_files, files;
  for (const std::string& f : ListFiles(ref)) if (!IsTemporary(f)) ref_files.push_back(f);
  for (const std::string& f : ListFiles(dir)) if (!IsTemporary(f)) files.push_back(f);
  for (const std::string& f : ref_files) {
    if (!std::binary_search(files.begin(), files.end(), f)) {
      std::printf("MISSING %s\n", f.c_str());
      ++problems;
    }
  }
  for (const std::string& f : files) {
    if (!std::binary_search(ref_files.begin(), ref_files.end(), f)) {
      std::printf("EXTRA %s\n", f.c_str());
      ++problems;
      continue;
    }
    const std::vector<uint8_t> a = ReadFileBytes(JoinPath(ref, f));
    const std::vector<uint8_t> b = ReadFileBytes(JoinPath(dir, f));
    if (a == b) {
      ++identical;
      continue;
    }
    if (LowerExtension(f) == ".json") {
      nlohmann::json ja = nlohmann::json::parse(a.begin(), a.end());
      nlohmann::json jb = nlohmann::json::parse(b.begin(), b.end());
      StripVolatile(ja, &removed);
      StripVolatile(jb, &removed);
      if (ja == jb) {
        ++json_equal;
        continue;
      }
      std::printf("DIFFERENT json %s (beyond timing/status fields)\n", f.c_str());
    } else {
      std::printf("DIFFERENT bytes %s (%zu vs %zu bytes)\n", f.c_str(), a.size(), b.size());
    }
    ++problems;
  }
  std::string keys;
  for (const std::string& k : removed) keys += (keys.empty() ? "" : ",") + k;
  std::printf("compare %s vs %s: %d byte-identical, %d JSON equal without [%s], %d problems\n", dir.c_str(),
              ref.c_str(), identical, json_equal, keys.c_str(), problems);
  return problems == 0 ? 0 : 1;
}

}  // namespace

int main(int argc, char** argv) {
  SetLogLevel(LogLevel::kError);
  const std::vector<std::string> args(argv + 1, argv + argc);
  try {
    if (args.size() >= 2 && args[0] == "parse") {
      return Parse(args[1], args.size() > 2 && args[2] == "--no-tmp");
    }
    if (args.size() >= 3 && args[0] == "compare") {
      for (size_t i = 3; i + 1 < args.size(); i += 2) {
        if (args[i] != "--ignore") break;
        g_ignored_keys.insert(args[i + 1]);
      }
      if ((args.size() - 3) != 2 * g_ignored_keys.size()) {
        std::fprintf(stderr, "igev_resume_check: compare takes REF DIR [--ignore KEY]...\n");
        return 2;
      }
      return Compare(args[1], args[2]);
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "igev_resume_check: %s\n", e.what());
    return 1;
  }
  std::fprintf(stderr, "usage: igev_resume_check parse DIR [--no-tmp] | compare REF DIR [--ignore KEY]...\n");
  return 2;
}
