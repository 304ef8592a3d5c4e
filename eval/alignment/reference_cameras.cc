#include "eval/alignment/reference_cameras.h"

#include <Eigen/LU>
#include <Eigen/SVD>
#include <algorithm>
#include <cctype>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <istream>
#include <set>
#include <sstream>

#include "io/base/check.h"
#include "io/base/file_util.h"
#include "io/base/logging.h"
#include "io/colmap_model.h"
#include "io/mvsnet_io.h"

namespace igev::align {
namespace fs = std::filesystem;
namespace {

bool EndsWith(const std::string& s, const std::string& suffix) {
  return s.size() >= suffix.size() && s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

double ReadNumber(std::istream& in, const std::string& source, const std::string& what) {
  std::string token;
  if (!(in >> token)) THROW_DATA_ERROR(source) << "unexpected end of file while reading " << what;
  size_t used = 0;
  double value = 0;
  try {
    value = std::stod(token, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used != token.size() || !std::isfinite(value)) {
    THROW_DATA_ERROR(source) << "expected a finite number for " << what << ", got '" << token << "'";
  }
  return value;
}

Eigen::Matrix3d ReadMatrix3(std::istream& in, const std::string& source, const std::string& what) {
  Eigen::Matrix3d m;
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) m(r, c) = ReadNumber(in, source, what);
  }
  return m;
}

void CheckRotation(const Eigen::Matrix3d& R, const std::string& source, const std::string& what) {
  // The benchmarks print 6-17 digits; 1e-3 accepts the shortest while rejecting a scaled or
  // mis-ordered matrix.
  const double orthonormality = (R.transpose() * R - Eigen::Matrix3d::Identity()).norm();
  if (!(orthonormality < 1e-3) || !(R.determinant() > 0)) {
    THROW_DATA_ERROR(source) << what << " is not a rotation matrix (|R^T R - I| = " << orthonormality
                             << ", det = " << R.determinant() << ")";
  }
}

// Nearest rotation (SVD): the files print 6 digits, and with an exactly orthonormal R the centre
// recomputed from t = -R C is C again to machine precision.
Eigen::Matrix3d NearestRotation(const Eigen::Matrix3d& m) {
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(m, Eigen::ComputeFullU | Eigen::ComputeFullV);
  return svd.matrixU() * svd.matrixV().transpose();
}

void CheckIntrinsics(const Eigen::Matrix3d& K, const std::string& source, const std::string& what) {
  if (!(K(0, 0) > 0) || !(K(1, 1) > 0) || std::abs(K(2, 2) - 1.0) > 1e-6 || K(1, 0) != 0 || K(2, 0) != 0 ||
      K(2, 1) != 0) {
    THROW_DATA_ERROR(source) << what << " is not an intrinsic matrix [fx s cx; 0 fy cy; 0 0 1]";
  }
}

void CheckUniqueNames(const std::vector<ReferenceCamera>& cameras, const std::string& source) {
  std::set<std::string> names;
  for (const auto& c : cameras) {
    if (!names.insert(c.name).second) THROW_DATA_ERROR(source) << "duplicate camera name '" << c.name << "'";
  }
}

std::vector<std::string> ListFilesWithSuffix(const std::string& dir, const std::string& suffix) {
  std::vector<std::string> files;
  std::error_code ec;
  for (fs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
    const std::string name = it->path().filename().string();
    if (EndsWith(name, suffix) && it->is_regular_file()) files.push_back(it->path().string());
  }
  std::sort(files.begin(), files.end());
  return files;
}

std::string FindMvsnetCamDir(const std::string& dir) {
  for (const std::string& candidate : {dir, JoinPath(dir, "cams"), JoinPath(dir, "cams_1")}) {
    if (DirExists(candidate) && !ListFilesWithSuffix(candidate, "_cam.txt").empty()) return candidate;
  }
  return "";
}

bool HasColmapModel(const std::string& path) {
  for (const std::string& dir : {path, JoinPath(path, "sparse"), JoinPath(path, "sparse/0")}) {
    if (FileExists(JoinPath(dir, "images.bin")) || FileExists(JoinPath(dir, "images.txt"))) return true;
  }
  return false;
}

bool AllDigits(const std::string& s) {
  return !s.empty() && std::all_of(s.begin(), s.end(), [](unsigned char c) { return std::isdigit(c) != 0; });
}

// Decimal value of a digit string without leading zeros (arbitrary length, no overflow).
std::string CanonicalNumber(const std::string& digits) {
  const size_t first = digits.find_first_not_of('0');
  return first == std::string::npos ? "0" : digits.substr(first);
}

std::string DecrementNumber(const std::string& digits) {
  std::string n = CanonicalNumber(digits);
  if (n == "0") return "-1";
  int i = static_cast<int>(n.size()) - 1;
  while (n[i] == '0') n[i--] = '9';
  --n[i];
  return CanonicalNumber(n);
}

}  // namespace

ReferenceFormat ReferenceFormatFromName(const std::string& name) {
  if (name == "auto") return ReferenceFormat::kAuto;
  if (name == "par") return ReferenceFormat::kMiddleburyPar;
  if (name == "strecha") return ReferenceFormat::kStrecha;
  if (name == "mvsnet") return ReferenceFormat::kMvsnet;
  if (name == "colmap") return ReferenceFormat::kColmap;
  THROW_CHECK(false) << "unknown reference format '" << name << "' (expected auto, par, strecha, mvsnet or colmap)";
  return ReferenceFormat::kAuto;
}

std::string ReferenceFormatName(ReferenceFormat format) {
  switch (format) {
    case ReferenceFormat::kAuto:
      return "auto";
    case ReferenceFormat::kMiddleburyPar:
      return "par";
    case ReferenceFormat::kStrecha:
      return "strecha";
    case ReferenceFormat::kMvsnet:
      return "mvsnet";
    case ReferenceFormat::kColmap:
      return "colmap";
  }
  return "?";
}

std::vector<ReferenceCamera> ReadMiddleburyPar(std::istream& in, const std::string& source) {
  std::string count_token;
  if (!(in >> count_token)) THROW_DATA_ERROR(source) << "empty file (expected the number of images)";
  if (!AllDigits(count_token) || count_token.size() > 9) {
    THROW_DATA_ERROR(source) << "the first token must be the number of images, got '" << count_token << "'";
  }
  const int count = std::stoi(count_token);
  if (count <= 0) THROW_DATA_ERROR(source) << "the number of images is " << count;
  std::vector<ReferenceCamera> cameras;
  // The count comes from the file: reserve only what a plausible file holds (each record is at least
  // 22 tokens); a wrong count then fails on the first missing record instead of allocating gigabytes.
  cameras.reserve(std::min(count, 4096));
  for (int i = 0; i < count; ++i) {
    ReferenceCamera camera;
    if (!(in >> camera.name)) {
      THROW_DATA_ERROR(source) << "the header announces " << count << " images but the file ends after " << i;
    }
    const std::string what = "record " + std::to_string(i + 1) + " ('" + camera.name + "')";
    camera.K = ReadMatrix3(in, source, what + " K");
    camera.R = ReadMatrix3(in, source, what + " R");
    for (int k = 0; k < 3; ++k) camera.t[k] = ReadNumber(in, source, what + " t");
    CheckIntrinsics(camera.K, source, what + " K");
    CheckRotation(camera.R, source, what + " R");
    cameras.push_back(std::move(camera));
  }
  std::string extra;
  if (in >> extra) {
    THROW_DATA_ERROR(source) << "unexpected data after the " << count << " announced records: '" << extra << "'";
  }
  CheckUniqueNames(cameras, source);
  return cameras;
}

std::vector<ReferenceCamera> ReadMiddleburyPar(const std::string& path) {
  std::ifstream in = OpenInputFile(path, /*binary=*/false);
  return ReadMiddleburyPar(in, path);
}

ReferenceCamera ReadStrechaCamera(std::istream& in, const std::string& source, const std::string& name) {
  ReferenceCamera camera;
  camera.name = name;
  camera.K = ReadMatrix3(in, source, "K");
  CheckIntrinsics(camera.K, source, "K");
  for (int k = 0; k < 3; ++k) ReadNumber(in, source, "distortion");
  const Eigen::Matrix3d cam_to_world = ReadMatrix3(in, source, "R (camera-to-world)");
  CheckRotation(cam_to_world, source, "R (camera-to-world)");
  Eigen::Vector3d center;
  for (int k = 0; k < 3; ++k) center[k] = ReadNumber(in, source, "camera centre C");
  const double width = ReadNumber(in, source, "width");
  const double height = ReadNumber(in, source, "height");
  if (!(width >= 1 && height >= 1) || width != std::floor(width) || height != std::floor(height) || width > 1e6 ||
      height > 1e6) {
    THROW_DATA_ERROR(source) << "bad image size " << width << " x " << height;
  }
  std::string extra;
  if (in >> extra) THROW_DATA_ERROR(source) << "unexpected data after the image size: '" << extra << "'";
  camera.R = NearestRotation(cam_to_world.transpose());
  camera.t = -camera.R * center;
  camera.width = static_cast<int>(width);
  camera.height = static_cast<int>(height);
  return camera;
}

ReferenceCamera ReadStrechaCamera(const std::string& path) {
  std::string name = fs::path(path).filename().string();
  if (EndsWith(name, ".camera")) name.resize(name.size() - 7);
  std::ifstream in = OpenInputFile(path, /*binary=*/false);
  return ReadStrechaCamera(in, path, name);
}

std::vector<ReferenceCamera> ReadStrechaCameraDir(const std::string& dir) {
  const std::vector<std::string> files = ListFilesWithSuffix(dir, ".camera");
  if (files.empty()) THROW_DATA_ERROR(dir) << "no *.camera files (Strecha format) in this folder";
  std::vector<ReferenceCamera> cameras;
  for (const auto& file : files) cameras.push_back(ReadStrechaCamera(file));
  CheckUniqueNames(cameras, dir);
  return cameras;
}

std::vector<ReferenceCamera> ReadMvsnetCameraDir(const std::string& dir) {
  const std::string cam_dir = FindMvsnetCamDir(dir);
  if (cam_dir.empty()) THROW_DATA_ERROR(dir) << "no *_cam.txt files here or in cams/ or cams_1/";
  std::vector<ReferenceCamera> cameras;
  for (const auto& file : ListFilesWithSuffix(cam_dir, "_cam.txt")) {
    const io::MvsnetCamera mvsnet = io::ReadMvsnetCamera(file);
    ReferenceCamera camera;
    camera.name = fs::path(file).filename().string();
    camera.K = mvsnet.intrinsic;
    camera.R = mvsnet.extrinsic.topLeftCorner<3, 3>();
    camera.t = mvsnet.extrinsic.topRightCorner<3, 1>();
    CheckRotation(camera.R, file, "extrinsic rotation");
    cameras.push_back(std::move(camera));
  }
  return cameras;
}

std::vector<ReferenceCamera> ReadColmapReference(const std::string& path) {
  const io::SparseModel model = io::ReadSparseModel(path);
  std::vector<ReferenceCamera> cameras;
  for (const auto& [id, image] : model.images) {
    ReferenceCamera camera;
    camera.name = image.name;
    camera.R = image.R();
    camera.t = image.tvec;
    const auto cam = model.cameras.find(image.camera_id);
    if (cam != model.cameras.end()) {
      camera.width = static_cast<int>(cam->second.width);
      camera.height = static_cast<int>(cam->second.height);
      try {
        camera.K = cam->second.K();
      } catch (const Error&) {
        // Non-pinhole model: K is not needed for the alignment, keep the identity.
      }
    }
    cameras.push_back(std::move(camera));
  }
  if (cameras.empty()) THROW_DATA_ERROR(path) << "the COLMAP model has no registered images";
  return cameras;
}

ReferenceFormat DetectReferenceFormat(const std::string& path) {
  if (FileExists(path) && !DirExists(path)) {
    if (EndsWith(path, ".camera")) return ReferenceFormat::kStrecha;
    return ReferenceFormat::kMiddleburyPar;
  }
  if (!DirExists(path)) THROW_DATA_ERROR(path) << "reference cameras not found (no such file or folder)";
  if (!ListFilesWithSuffix(path, ".camera").empty()) return ReferenceFormat::kStrecha;
  if (!FindMvsnetCamDir(path).empty()) return ReferenceFormat::kMvsnet;
  if (HasColmapModel(path)) return ReferenceFormat::kColmap;
  const std::vector<std::string> par = ListFilesWithSuffix(path, "_par.txt");
  if (par.size() == 1) return ReferenceFormat::kMiddleburyPar;
  THROW_DATA_ERROR(path) << "cannot tell the reference format: expected a *_par.txt file, a folder of *.camera "
                            "files, a folder with *_cam.txt (or cams/), or a COLMAP model";
  return ReferenceFormat::kAuto;
}

std::vector<ReferenceCamera> ReadReferenceCameras(const std::string& path, ReferenceFormat format) {
  if (format == ReferenceFormat::kAuto) format = DetectReferenceFormat(path);
  switch (format) {
    case ReferenceFormat::kMiddleburyPar:
      if (DirExists(path)) return ReadMiddleburyPar(ListFilesWithSuffix(path, "_par.txt").at(0));
      return ReadMiddleburyPar(path);
    case ReferenceFormat::kStrecha:
      if (!DirExists(path)) return {ReadStrechaCamera(path)};
      return ReadStrechaCameraDir(path);
    case ReferenceFormat::kMvsnet:
      return ReadMvsnetCameraDir(path);
    case ReferenceFormat::kColmap:
      return ReadColmapReference(path);
    case ReferenceFormat::kAuto:
      break;
  }
  THROW_DATA_ERROR(path) << "unsupported reference format";
  return {};
}

std::string MatchKey(const std::string& name) {
  std::string stem = fs::path(name).filename().string();
  if (EndsWith(stem, ".camera")) stem.resize(stem.size() - 7);
  const size_t dot = stem.rfind('.');
  if (dot != std::string::npos && dot > 0) stem.resize(dot);
  if (EndsWith(stem, "_cam") && stem.size() > 4) stem.resize(stem.size() - 4);
  if (stem.rfind("rect_", 0) == 0) {
    const size_t end = stem.find('_', 5);
    const std::string digits = stem.substr(5, end == std::string::npos ? std::string::npos : end - 5);
    if (AllDigits(digits)) return DecrementNumber(digits);
  }
  if (AllDigits(stem)) return CanonicalNumber(stem);
  return stem;
}

}  // namespace igev::align
