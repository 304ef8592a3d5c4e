#include "io/mvsnet_io.h"

#include <Eigen/LU>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <set>
#include <sstream>

#include "io/base/check.h"
#include "io/base/file_util.h"

namespace igev::io {
namespace {

// One whitespace-separated token with the (1-based) line it came from, for error messages.
struct Token {
  std::string text;
  int line = 0;
};

std::vector<Token> Tokenize(std::istream& in, const std::string& source) {
  std::vector<Token> tokens;
  std::string line;
  int line_no = 0;
  while (std::getline(in, line)) {
    ++line_no;
    std::istringstream words(line);
    std::string word;
    while (words >> word) tokens.push_back({word, line_no});
  }
  if (in.bad()) THROW_DATA_ERROR(source) << "read error";
  return tokens;
}

// Parses a finite double; the whole token must be a number.
double ParseDouble(const Token& token, const std::string& source, const char* what) {
  const char* begin = token.text.c_str();
  char* end = nullptr;
  const double value = std::strtod(begin, &end);
  if (end == begin || *end != '\0') {
    THROW_DATA_ERROR(source) << "line " << token.line << ": expected a number for " << what << ", got '"
                             << token.text << "'";
  }
  if (!std::isfinite(value)) {
    THROW_DATA_ERROR(source) << "line " << token.line << ": non-finite value '" << token.text << "' in " << what;
  }
  return value;
}

int ParseInt(const Token& token, const std::string& source, const char* what) {
  int value = 0;
  const char* begin = token.text.data();
  const char* end = begin + token.text.size();
  const auto [ptr, ec] = std::from_chars(begin, end, value);
  if (ec != std::errc() || ptr != end) {
    THROW_DATA_ERROR(source) << "line " << token.line << ": expected an integer for " << what << ", got '"
                             << token.text << "'";
  }
  return value;
}

// Shortest representation that reads back to the same double.
std::string FormatDouble(double value) {
  char buf[64];
  const auto [ptr, ec] = std::to_chars(buf, buf + sizeof(buf), value);
  THROW_CHECK(ec == std::errc());
  return std::string(buf, ptr);
}

std::string ViewFileName(int view_id, const char* suffix) {
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%08d%s", view_id, suffix);
  return buf;
}

}  // namespace

double MvsnetCamera::depth_min() const {
  THROW_CHECK(!depth_tokens.empty()) << "camera has no depth line";
  return depth_tokens.front();
}

double MvsnetCamera::depth_max() const {
  THROW_CHECK(!depth_tokens.empty()) << "camera has no depth line";
  return depth_tokens.back();
}

MvsnetCamera ReadMvsnetCamera(const std::string& path) {
  std::ifstream in = OpenInputFile(path, /*binary=*/false);
  return ReadMvsnetCamera(in, path);
}

MvsnetCamera ReadMvsnetCamera(std::istream& in, const std::string& source) {
  const std::vector<Token> tokens = Tokenize(in, source);
  MvsnetCamera camera;
  size_t pos = 0;
  auto expect_keyword = [&](const char* keyword) {
    if (pos >= tokens.size()) THROW_DATA_ERROR(source) << "truncated: missing '" << keyword << "' block";
    if (tokens[pos].text != keyword) {
      THROW_DATA_ERROR(source) << "line " << tokens[pos].line << ": expected '" << keyword << "', got '"
                               << tokens[pos].text << "'";
    }
    ++pos;
  };
  auto next_number = [&](const char* what) {
    if (pos >= tokens.size()) THROW_DATA_ERROR(source) << "truncated inside the " << what << " block";
    return ParseDouble(tokens[pos++], source, what);
  };

  expect_keyword("extrinsic");
  for (int r = 0; r < 4; ++r) {
    for (int c = 0; c < 4; ++c) camera.extrinsic(r, c) = next_number("extrinsic");
  }
  expect_keyword("intrinsic");
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) camera.intrinsic(r, c) = next_number("intrinsic");
  }
  if (pos >= tokens.size()) THROW_DATA_ERROR(source) << "truncated: missing the depth line after the intrinsics";
  const int depth_line = tokens[pos].line;
  while (pos < tokens.size() && tokens[pos].line == depth_line) {
    camera.depth_tokens.push_back(ParseDouble(tokens[pos++], source, "the depth line"));
  }
  if (pos < tokens.size()) {
    THROW_DATA_ERROR(source) << "line " << tokens[pos].line << ": unexpected content after the depth line: '"
                             << tokens[pos].text << "'";
  }

  // Sanity of the geometry: a rigid world-to-camera transform and an upper-triangular K.
  const Eigen::RowVector4d last_row = camera.extrinsic.row(3);
  if ((last_row - Eigen::RowVector4d(0, 0, 0, 1)).cwiseAbs().maxCoeff() > 1e-6) {
    THROW_DATA_ERROR(source) << "extrinsic last row must be 0 0 0 1, got " << last_row;
  }
  const Eigen::Matrix3d R = camera.extrinsic.topLeftCorner<3, 3>();
  const double ortho_error = (R * R.transpose() - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
  if (ortho_error > 1e-3 || R.determinant() < 0) {
    THROW_DATA_ERROR(source) << "extrinsic rotation is not a rotation (|R R^T - I| = " << ortho_error
                             << ", det = " << R.determinant() << ")";
  }
  const Eigen::Matrix3d& K = camera.intrinsic;
  if (K(1, 0) != 0 || K(2, 0) != 0 || K(2, 1) != 0 || K(2, 2) != 1) {
    THROW_DATA_ERROR(source) << "intrinsic must be [fx s cx; 0 fy cy; 0 0 1], got rows " << K.row(1) << " / "
                             << K.row(2);
  }
  if (!(K(0, 0) > 0 && K(1, 1) > 0)) {
    THROW_DATA_ERROR(source) << "intrinsic focal lengths must be positive (fx " << K(0, 0) << ", fy " << K(1, 1)
                             << ")";
  }
  if (camera.depth_tokens.size() > 4) {
    THROW_DATA_ERROR(source) << "line " << depth_line << ": depth line has " << camera.depth_tokens.size()
                             << " numbers, expected 1 to 4 (depth_min interval [num [depth_max]])";
  }
  return camera;
}

void WriteMvsnetCamera(const std::string& path, const MvsnetCamera& camera) {
  WriteFileAtomically(path, [&](std::ostream& out) { WriteMvsnetCamera(out, camera); }, /*binary=*/false);
}

void WriteMvsnetCamera(std::ostream& out, const MvsnetCamera& camera) {
  THROW_CHECK(!camera.depth_tokens.empty()) << "MvsnetCamera needs at least depth_min on the depth line";
  THROW_CHECK_LE(camera.depth_tokens.size(), 4u);
  out << "extrinsic\n";
  for (int r = 0; r < 4; ++r) {
    for (int c = 0; c < 4; ++c) out << (c ? " " : "") << FormatDouble(camera.extrinsic(r, c));
    out << "\n";
  }
  out << "\nintrinsic\n";
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) out << (c ? " " : "") << FormatDouble(camera.intrinsic(r, c));
    out << "\n";
  }
  out << "\n";
  for (size_t i = 0; i < camera.depth_tokens.size(); ++i) {
    out << (i ? " " : "") << FormatDouble(camera.depth_tokens[i]);
  }
  out << "\n";
}

std::vector<ViewPair> ReadPairFile(const std::string& path) {
  std::ifstream in = OpenInputFile(path, /*binary=*/false);
  return ReadPairFile(in, path);
}

std::vector<ViewPair> ReadPairFile(std::istream& in, const std::string& source) {
  const std::vector<Token> tokens = Tokenize(in, source);
  if (tokens.empty()) THROW_DATA_ERROR(source) << "empty pair file";
  size_t pos = 0;
  const int num_views = ParseInt(tokens[pos++], source, "the number of views");
  if (num_views < 0) THROW_DATA_ERROR(source) << "negative number of views " << num_views;
  // Each view needs at least two tokens (ref id and source count): bounds the reservation.
  if (static_cast<size_t>(num_views) > (tokens.size() - 1) / 2) {
    THROW_DATA_ERROR(source) << "truncated: declares " << num_views << " views but has only " << tokens.size()
                             << " tokens";
  }
  auto next = [&](const char* what) -> const Token& {
    if (pos >= tokens.size()) {
      THROW_DATA_ERROR(source) << "truncated: missing " << what << " (declared " << num_views << " views)";
    }
    return tokens[pos++];
  };

  std::vector<ViewPair> pairs;
  pairs.reserve(num_views);
  std::set<int> ref_ids;
  for (int v = 0; v < num_views; ++v) {
    ViewPair pair;
    const Token& ref_token = next("a reference view id");
    pair.ref_id = ParseInt(ref_token, source, "the reference view id");
    // Ids index the scan's cams/ and images/, not the entries of this file: a pair file may list
    // a subset of the views (ours does when views without sources are skipped), so only negative
    // ids are out of range here; CheckPairIds() checks against the number of views.
    if (pair.ref_id < 0) {
      THROW_DATA_ERROR(source) << "line " << ref_token.line << ": reference view id " << pair.ref_id
                               << " out of range (negative)";
    }
    if (!ref_ids.insert(pair.ref_id).second) {
      THROW_DATA_ERROR(source) << "line " << ref_token.line << ": reference view " << pair.ref_id
                               << " listed twice";
    }
    const Token& count_token = next("a source count");
    const int num_sources = ParseInt(count_token, source, "the number of source views");
    if (num_sources < 0) {
      THROW_DATA_ERROR(source) << "line " << count_token.line << ": view " << pair.ref_id << " has "
                               << num_sources << " source views";
    }
    if (static_cast<size_t>(num_sources) > (tokens.size() - pos) / 2) {
      THROW_DATA_ERROR(source) << "line " << count_token.line << ": truncated: view " << pair.ref_id
                               << " declares " << num_sources << " source views";
    }
    std::set<int> seen;
    for (int s = 0; s < num_sources; ++s) {
      const Token& id_token = next("a source view id");
      const int id = ParseInt(id_token, source, "a source view id");
      const double score = ParseDouble(next("a source view score"), source, "a source view score");
      if (id < 0) {
        THROW_DATA_ERROR(source) << "line " << id_token.line << ": source view id " << id << " of view "
                                 << pair.ref_id << " out of range (negative)";
      }
      if (id == pair.ref_id) {
        THROW_DATA_ERROR(source) << "line " << id_token.line << ": view " << id << " lists itself as a source";
      }
      if (!seen.insert(id).second) {
        THROW_DATA_ERROR(source) << "line " << id_token.line << ": view " << pair.ref_id << " lists source "
                                 << id << " twice";
      }
      pair.sources.emplace_back(id, score);
    }
    pairs.push_back(std::move(pair));
  }
  if (pos < tokens.size()) {
    THROW_DATA_ERROR(source) << "line " << tokens[pos].line << ": content after the " << num_views
                             << " declared views (count mismatch?): '" << tokens[pos].text << "'";
  }
  return pairs;
}

void CheckPairIds(const std::vector<ViewPair>& pairs, int num_views, const std::string& source) {
  for (const ViewPair& pair : pairs) {
    if (pair.ref_id < 0 || pair.ref_id >= num_views) {
      THROW_DATA_ERROR(source) << "reference view id " << pair.ref_id << " out of range [0, " << num_views << ")";
    }
    for (const auto& [id, score] : pair.sources) {
      if (id < 0 || id >= num_views) {
        THROW_DATA_ERROR(source) << "source view id " << id << " of view " << pair.ref_id << " out of range [0, "
                                 << num_views << ")";
      }
    }
  }
}

void WritePairFile(const std::string& path, const std::vector<ViewPair>& pairs) {
  WriteFileAtomically(path, [&](std::ostream& out) { WritePairFile(out, pairs); }, /*binary=*/false);
}

void WritePairFile(std::ostream& out, const std::vector<ViewPair>& pairs) {
  out << pairs.size() << "\n";
  for (const ViewPair& pair : pairs) {
    out << pair.ref_id << "\n" << pair.sources.size();
    for (const auto& [id, score] : pair.sources) out << " " << id << " " << FormatDouble(score);
    out << "\n";
  }
}

std::string FindMvsnetCameraPath(const std::string& scan_dir, int view_id) {
  const std::string name = ViewFileName(view_id, "_cam.txt");
  const std::string in_cams = JoinPath(JoinPath(scan_dir, "cams"), name);
  if (FileExists(in_cams)) return in_cams;
  const std::string in_cams_1 = JoinPath(JoinPath(scan_dir, "cams_1"), name);
  if (FileExists(in_cams_1)) return in_cams_1;
  THROW_DATA_ERROR(scan_dir) << "no camera file for view " << view_id << " (tried " << in_cams << " and "
                             << in_cams_1 << ")";
}

MvsnetScan ReadMvsnetScan(const std::string& scan_dir, bool require_images) {
  if (!DirExists(scan_dir)) THROW_DATA_ERROR(scan_dir) << "scan folder does not exist";
  MvsnetScan scan;
  scan.pair_path = JoinPath(scan_dir, "pair.txt");
  scan.pairs = ReadPairFile(scan.pair_path);
  std::vector<int> ids;
  std::set<int> seen;
  for (const ViewPair& pair : scan.pairs) {
    if (seen.insert(pair.ref_id).second) ids.push_back(pair.ref_id);
  }
  for (const ViewPair& pair : scan.pairs) {
    for (const auto& [src, score] : pair.sources) {
      if (seen.insert(src).second) ids.push_back(src);
    }
  }
  for (int id : ids) {
    MvsnetScanView view;
    view.id = id;
    view.name = ViewFileName(id, "");
    view.camera_path = FindMvsnetCameraPath(scan_dir, id);
    view.camera = ReadMvsnetCamera(view.camera_path);
    if (require_images) {
      view.image_path = FindMvsnetImagePath(scan_dir, id);
    } else {
      const std::string images = JoinPath(scan_dir, "images");
      const std::string jpg = JoinPath(images, ViewFileName(id, ".jpg"));
      const std::string png = JoinPath(images, ViewFileName(id, ".png"));
      view.image_path = !FileExists(jpg) && FileExists(png) ? png : jpg;
    }
    scan.views.push_back(std::move(view));
  }
  return scan;
}

std::string FindMvsnetImagePath(const std::string& scan_dir, int view_id) {
  const std::string images = JoinPath(scan_dir, "images");
  for (const char* ext : {".jpg", ".png"}) {
    const std::string path = JoinPath(images, ViewFileName(view_id, ext));
    if (FileExists(path)) return path;
  }
  THROW_DATA_ERROR(scan_dir) << "no image for view " << view_id << " (tried "
                             << JoinPath(images, ViewFileName(view_id, ".jpg|.png")) << ")";
}

}  // namespace igev::io
