// COLMAP model types, camera models, model folder resolution, validation and the binary format.
// The text format lives in colmap_model_text.cc.
#include "io/colmap_model.h"

#include <array>
#include <cmath>
#include <cstring>
#include <fstream>
#include <istream>
#include <ostream>
#include <set>

#include "io/base/check.h"
#include "io/base/file_util.h"
#include "io/base/logging.h"

namespace igev::io {
namespace {

// COLMAP's binary files are little-endian; we read and write them with memcpy on the host.
static_assert(__BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__, "the COLMAP binary I/O assumes a little-endian host");

struct ModelInfo {
  const char* name;
  int num_params;
  // Indices of fx, fy, cx, cy in params (fx == fy for single-focal models).
  int fx, fy, cx, cy;
};

// Index = model id, from COLMAP src/colmap/sensor/models.h (3.12). EQUIRECTANGULAR (17, spherical,
// no intrinsics matrix) is deliberately unknown: nothing in this project can use it.
constexpr std::array<ModelInfo, 17> kModels = {{
    {"SIMPLE_PINHOLE", 3, 0, 0, 1, 2},
    {"PINHOLE", 4, 0, 1, 2, 3},
    {"SIMPLE_RADIAL", 4, 0, 0, 1, 2},
    {"RADIAL", 5, 0, 0, 1, 2},
    {"OPENCV", 8, 0, 1, 2, 3},
    {"OPENCV_FISHEYE", 8, 0, 1, 2, 3},
    {"FULL_OPENCV", 12, 0, 1, 2, 3},
    {"FOV", 5, 0, 1, 2, 3},
    {"SIMPLE_RADIAL_FISHEYE", 4, 0, 0, 1, 2},
    {"RADIAL_FISHEYE", 5, 0, 0, 1, 2},
    {"THIN_PRISM_FISHEYE", 12, 0, 1, 2, 3},
    {"RAD_TAN_THIN_PRISM_FISHEYE", 16, 0, 1, 2, 3},
    {"SIMPLE_DIVISION", 4, 0, 0, 1, 2},
    {"DIVISION", 5, 0, 1, 2, 3},
    {"SIMPLE_FISHEYE", 3, 0, 0, 1, 2},
    {"FISHEYE", 4, 0, 1, 2, 3},
    {"EUCM", 6, 0, 1, 2, 3},
}};

const ModelInfo& Info(int model_id) {
  THROW_CHECK(IsKnownCameraModel(model_id)) << "unknown COLMAP camera model id " << model_id;
  return kModels[model_id];
}

// Bytes left in a seekable stream, or -1 when it cannot tell.
int64_t RemainingBytes(std::istream& in) {
  const std::streampos here = in.tellg();
  if (here < 0) {
    in.clear();
    return -1;
  }
  in.seekg(0, std::ios::end);
  const std::streampos end = in.tellg();
  in.clear();
  in.seekg(here);
  return end < 0 ? -1 : static_cast<int64_t>(end - here);
}

// Little-endian reader that names the stream on every failure and never allocates from a count
// without checking it against the bytes left in the stream.
class BinaryReader {
 public:
  BinaryReader(std::istream& in, const std::string& source) : in_(in), source_(source) {}

  template <typename T>
  T Read(const char* what) {
    T value;
    in_.read(reinterpret_cast<char*>(&value), sizeof(T));
    if (in_.gcount() != static_cast<std::streamsize>(sizeof(T))) {
      THROW_DATA_ERROR(source_) << "truncated file: cannot read " << what;
    }
    return value;
  }

  double ReadFinite(const char* what) {
    const double value = Read<double>(what);
    if (!std::isfinite(value)) THROW_DATA_ERROR(source_) << "non-finite " << what;
    return value;
  }

  std::string ReadString(const char* what) {
    std::string text;
    for (;;) {
      const int c = in_.get();
      if (c == EOF) THROW_DATA_ERROR(source_) << "truncated file inside " << what;
      if (c == '\0') break;
      text.push_back(static_cast<char>(c));
      if (text.size() > 65536) THROW_DATA_ERROR(source_) << what << " is not NUL-terminated within 64 KiB";
    }
    return text;
  }

  // Reads a u64 count of records at least `min_record_bytes` long each and checks it against the
  // remaining file size (when the stream can tell), so a corrupt count never triggers a huge
  // allocation or a long loop.
  uint64_t ReadCount(const char* what, uint64_t min_record_bytes) {
    const uint64_t count = Read<uint64_t>(what);
    const int64_t remaining = RemainingBytes(in_);
    if (remaining >= 0 && min_record_bytes > 0 && count > static_cast<uint64_t>(remaining) / min_record_bytes) {
      THROW_DATA_ERROR(source_) << "corrupt or truncated file: " << what << " = " << count << " needs at least "
                                << min_record_bytes << " bytes each, but only " << remaining << " bytes remain";
    }
    return count;
  }

  void ExpectEnd() {
    if (in_.peek() != EOF) THROW_DATA_ERROR(source_) << "unexpected data after the last record";
  }

  const std::string& source() const { return source_; }

 private:
  std::istream& in_;
  const std::string& source_;
};

// Reservations are capped: counts are verified against the file size, but a stream that cannot seek
// is only bounded by its actual content.
size_t CappedReserve(uint64_t count) { return static_cast<size_t>(std::min<uint64_t>(count, 1u << 20)); }

template <typename T>
void Write(std::ostream& out, const T& value) {
  out.write(reinterpret_cast<const char*>(&value), sizeof(T));
}

void WriteOrThrow(const std::string& path, const std::function<void(std::ostream&)>& write, bool binary) {
  WriteFileAtomically(path, write, binary);
}

bool HasModelFiles(const std::string& dir) {
  return FileExists(JoinPath(dir, "cameras.bin")) || FileExists(JoinPath(dir, "cameras.txt"));
}

}  // namespace

int CameraModelNumParams(int model_id) { return Info(model_id).num_params; }

std::string CameraModelName(int model_id) { return Info(model_id).name; }

int CameraModelIdFromName(const std::string& name) {
  for (size_t i = 0; i < kModels.size(); ++i) {
    if (name == kModels[i].name) return static_cast<int>(i);
  }
  THROW_CHECK(false) << "unknown COLMAP camera model name '" << name << "'";
  return -1;
}

bool IsKnownCameraModel(int model_id) { return model_id >= 0 && model_id < static_cast<int>(kModels.size()); }

bool Camera::IsPinhole() const {
  return model_id == static_cast<int>(CameraModelId::kSimplePinhole) ||
         model_id == static_cast<int>(CameraModelId::kPinhole);
}

Eigen::Matrix3d Camera::K() const {
  const ModelInfo& info = Info(model_id);
  THROW_CHECK_EQ(static_cast<int>(params.size()), info.num_params)
      << "camera " << camera_id << " (" << info.name << ") has the wrong number of parameters";
  Eigen::Matrix3d K = Eigen::Matrix3d::Identity();
  K(0, 0) = params[info.fx];
  K(1, 1) = params[info.fy];
  K(0, 2) = params[info.cx];
  K(1, 2) = params[info.cy];
  return K;
}

Eigen::Matrix3d Image::R() const {
  return Eigen::Quaterniond(qvec(0), qvec(1), qvec(2), qvec(3)).normalized().toRotationMatrix();
}

Eigen::Matrix4d Image::WorldToCamera() const {
  Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
  T.topLeftCorner<3, 3>() = R();
  T.topRightCorner<3, 1>() = tvec;
  return T;
}

Eigen::Vector3d Image::ProjectionCenter() const { return -R().transpose() * tvec; }

void SparseModel::Validate(const std::string& source) const {
  for (const auto& [id, camera] : cameras) {
    if (id != camera.camera_id) THROW_DATA_ERROR(source) << "camera map key " << id << " != camera_id " << camera.camera_id;
    if (!IsKnownCameraModel(camera.model_id)) {
      THROW_DATA_ERROR(source) << "camera " << id << " has unknown model id " << camera.model_id;
    }
    if (static_cast<int>(camera.params.size()) != CameraModelNumParams(camera.model_id)) {
      THROW_DATA_ERROR(source) << "camera " << id << " (" << CameraModelName(camera.model_id) << ") has "
                               << camera.params.size() << " parameters, expected "
                               << CameraModelNumParams(camera.model_id);
    }
    if (camera.width == 0 || camera.height == 0) {
      THROW_DATA_ERROR(source) << "camera " << id << " has size " << camera.width << " x " << camera.height;
    }
  }
  size_t dangling = 0;
  for (const auto& [id, image] : images) {
    if (id != image.image_id) THROW_DATA_ERROR(source) << "image map key " << id << " != image_id " << image.image_id;
    if (cameras.count(image.camera_id) == 0) {
      THROW_DATA_ERROR(source) << "image " << id << " (" << image.name << ") references missing camera "
                               << image.camera_id;
    }
    if (!(image.qvec.norm() > 0) || !image.qvec.allFinite() || !image.tvec.allFinite()) {
      THROW_DATA_ERROR(source) << "image " << id << " (" << image.name << ") has an invalid pose";
    }
    for (const Point2D& p : image.points2D) {
      if (p.point3D_id != kInvalidPoint3DId && points3D.count(p.point3D_id) == 0) ++dangling;
    }
  }
  for (const auto& [id, point] : points3D) {
    if (id != point.point3D_id) THROW_DATA_ERROR(source) << "point map key " << id << " != point3D_id " << point.point3D_id;
    for (const TrackElement& el : point.track) {
      const auto it = images.find(el.image_id);
      if (it == images.end()) {
        THROW_DATA_ERROR(source) << "point " << id << " has a track element in missing image " << el.image_id;
      }
      if (el.point2D_idx >= it->second.points2D.size()) {
        THROW_DATA_ERROR(source) << "point " << id << " references 2-D point " << el.point2D_idx << " of image "
                                 << el.image_id << ", which has only " << it->second.points2D.size();
      }
    }
  }
  // Tools that strip points3D (e.g. for depth-only workspaces) leave such references; harmless for
  // MVS, so only reported.
  if (dangling > 0) {
    LOG_WARNING << source << ": " << dangling << " 2-D points reference missing 3-D points";
  }
}

const Image* SparseModel::FindImageByName(const std::string& name) const {
  for (const auto& [id, image] : images) {
    if (image.name == name) return &image;
  }
  return nullptr;
}

std::string FindSparseModelDir(const std::string& path) {
  if (!DirExists(path)) THROW_DATA_ERROR(path) << "COLMAP model folder does not exist";
  const std::vector<std::string> candidates = {path, JoinPath(path, "sparse"), JoinPath(JoinPath(path, "sparse"), "0"),
                                               JoinPath(path, "0")};
  for (const std::string& dir : candidates) {
    if (HasModelFiles(dir)) return dir;
  }
  THROW_DATA_ERROR(path) << "no COLMAP model (cameras.bin or cameras.txt) in it, nor in sparse/, sparse/0/ or 0/";
}

SparseModel ReadSparseModel(const std::string& path) {
  const std::string dir = FindSparseModelDir(path);
  auto file = [&](const char* name) { return JoinPath(dir, name); };
  SparseModel model;
  // The binary form is preferred when both exist (COLMAP writes .bin by default; .txt is usually an
  // export). Each file falls back to .txt on its own; rigs.* and frames.* (COLMAP >= 3.12) are ignored.
  const bool binary = FileExists(file("cameras.bin"));
  if (binary) {
    model.cameras = ReadCamerasBinary(file("cameras.bin"));
  } else {
    model.cameras = ReadCamerasText(file("cameras.txt"));
  }
  if (FileExists(file("images.bin"))) {
    model.images = ReadImagesBinary(file("images.bin"));
  } else if (FileExists(file("images.txt"))) {
    model.images = ReadImagesText(file("images.txt"));
  } else {
    THROW_DATA_ERROR(dir) << "COLMAP model has cameras but no images.bin or images.txt";
  }
  if (FileExists(file("points3D.bin"))) {
    model.points3D = ReadPoints3DBinary(file("points3D.bin"));
  } else if (FileExists(file("points3D.txt"))) {
    model.points3D = ReadPoints3DText(file("points3D.txt"));
  } else {
    THROW_DATA_ERROR(dir) << "COLMAP model has cameras but no points3D.bin or points3D.txt";
  }
  if (FileExists(file("rigs.bin")) || FileExists(file("rigs.txt")) || FileExists(file("frames.bin")) ||
      FileExists(file("frames.txt"))) {
    LOG_DEBUG << dir << ": ignoring rigs/frames files (single-camera rigs assumed)";
  }
  model.Validate(dir);
  return model;
}

void WriteSparseModelBinary(const std::string& dir, const SparseModel& model) {
  CreateDirs(dir);
  WriteOrThrow(JoinPath(dir, "cameras.bin"), [&](std::ostream& out) { WriteCamerasBinary(out, model.cameras); }, true);
  WriteOrThrow(JoinPath(dir, "images.bin"), [&](std::ostream& out) { WriteImagesBinary(out, model.images); }, true);
  WriteOrThrow(JoinPath(dir, "points3D.bin"), [&](std::ostream& out) { WritePoints3DBinary(out, model.points3D); },
               true);
}

void WriteSparseModelText(const std::string& dir, const SparseModel& model) {
  CreateDirs(dir);
  WriteOrThrow(JoinPath(dir, "cameras.txt"), [&](std::ostream& out) { WriteCamerasText(out, model.cameras); }, false);
  WriteOrThrow(JoinPath(dir, "images.txt"), [&](std::ostream& out) { WriteImagesText(out, model.images); }, false);
  WriteOrThrow(JoinPath(dir, "points3D.txt"), [&](std::ostream& out) { WritePoints3DText(out, model.points3D); },
               false);
}

// ---------------------------------------------------------------------------------------------
// Binary format.

std::map<camera_t, Camera> ReadCamerasBinary(std::istream& in, const std::string& source) {
  BinaryReader reader(in, source);
  // Smallest record: id, model, width, height and the 3 parameters of SIMPLE_PINHOLE.
  const uint64_t count = reader.ReadCount("the number of cameras", 4 + 4 + 8 + 8 + 3 * 8);
  std::map<camera_t, Camera> cameras;
  for (uint64_t i = 0; i < count; ++i) {
    Camera camera;
    camera.camera_id = reader.Read<uint32_t>("camera_id");
    camera.model_id = reader.Read<int32_t>("model_id");
    if (!IsKnownCameraModel(camera.model_id)) {
      THROW_DATA_ERROR(source) << "camera " << camera.camera_id << " has unknown camera model id " << camera.model_id;
    }
    camera.width = reader.Read<uint64_t>("camera width");
    camera.height = reader.Read<uint64_t>("camera height");
    if (camera.width == 0 || camera.height == 0 || camera.width > (1u << 24) || camera.height > (1u << 24)) {
      THROW_DATA_ERROR(source) << "camera " << camera.camera_id << " has invalid size " << camera.width << " x "
                               << camera.height;
    }
    camera.params.resize(CameraModelNumParams(camera.model_id));
    for (double& p : camera.params) p = reader.ReadFinite("camera parameter");
    if (!cameras.emplace(camera.camera_id, camera).second) {
      THROW_DATA_ERROR(source) << "duplicate camera_id " << camera.camera_id;
    }
  }
  reader.ExpectEnd();
  return cameras;
}

std::map<image_t, Image> ReadImagesBinary(std::istream& in, const std::string& source) {
  BinaryReader reader(in, source);
  // Smallest record: id, pose, camera id, an empty name and a zero 2-D point count.
  const uint64_t count = reader.ReadCount("the number of images", 4 + 7 * 8 + 4 + 1 + 8);
  std::map<image_t, Image> images;
  for (uint64_t i = 0; i < count; ++i) {
    Image image;
    image.image_id = reader.Read<uint32_t>("image_id");
    for (int k = 0; k < 4; ++k) image.qvec(k) = reader.ReadFinite("image quaternion");
    for (int k = 0; k < 3; ++k) image.tvec(k) = reader.ReadFinite("image translation");
    if (!(image.qvec.norm() > 0)) THROW_DATA_ERROR(source) << "image " << image.image_id << " has a zero quaternion";
    image.camera_id = reader.Read<uint32_t>("image camera_id");
    image.name = reader.ReadString("image name");
    if (image.name.empty()) THROW_DATA_ERROR(source) << "image " << image.image_id << " has an empty name";
    const uint64_t num_points = reader.ReadCount("the number of 2-D points", 3 * 8);
    image.points2D.reserve(CappedReserve(num_points));
    for (uint64_t k = 0; k < num_points; ++k) {
      Point2D p;
      p.xy.x() = reader.ReadFinite("2-D point x");
      p.xy.y() = reader.ReadFinite("2-D point y");
      p.point3D_id = reader.Read<uint64_t>("2-D point's point3D_id");
      image.points2D.push_back(p);
    }
    const image_t id = image.image_id;
    if (!images.emplace(id, std::move(image)).second) THROW_DATA_ERROR(source) << "duplicate image_id " << id;
  }
  reader.ExpectEnd();
  return images;
}

std::map<point3D_t, Point3D> ReadPoints3DBinary(std::istream& in, const std::string& source) {
  BinaryReader reader(in, source);
  const uint64_t count = reader.ReadCount("the number of 3-D points", 8 + 3 * 8 + 3 + 8 + 8);
  std::map<point3D_t, Point3D> points;
  for (uint64_t i = 0; i < count; ++i) {
    Point3D point;
    point.point3D_id = reader.Read<uint64_t>("point3D_id");
    for (int k = 0; k < 3; ++k) point.xyz(k) = reader.ReadFinite("3-D point coordinate");
    for (int k = 0; k < 3; ++k) point.rgb(k) = reader.Read<uint8_t>("3-D point colour");
    point.error = reader.Read<double>("3-D point error");
    const uint64_t track_length = reader.ReadCount("the track length", 4 + 4);
    point.track.reserve(CappedReserve(track_length));
    for (uint64_t k = 0; k < track_length; ++k) {
      TrackElement el;
      el.image_id = reader.Read<uint32_t>("track image_id");
      el.point2D_idx = reader.Read<uint32_t>("track point2D_idx");
      point.track.push_back(el);
    }
    const point3D_t id = point.point3D_id;
    if (!points.emplace(id, std::move(point)).second) THROW_DATA_ERROR(source) << "duplicate point3D_id " << id;
  }
  reader.ExpectEnd();
  return points;
}

std::map<camera_t, Camera> ReadCamerasBinary(const std::string& path) {
  std::ifstream in = OpenInputFile(path);
  return ReadCamerasBinary(in, path);
}

std::map<image_t, Image> ReadImagesBinary(const std::string& path) {
  std::ifstream in = OpenInputFile(path);
  return ReadImagesBinary(in, path);
}

std::map<point3D_t, Point3D> ReadPoints3DBinary(const std::string& path) {
  std::ifstream in = OpenInputFile(path);
  return ReadPoints3DBinary(in, path);
}

void WriteCamerasBinary(std::ostream& out, const std::map<camera_t, Camera>& cameras) {
  Write<uint64_t>(out, cameras.size());
  for (const auto& [id, camera] : cameras) {
    THROW_CHECK_EQ(static_cast<int>(camera.params.size()), CameraModelNumParams(camera.model_id))
        << "camera " << id << " has the wrong number of parameters";
    Write<uint32_t>(out, camera.camera_id);
    Write<int32_t>(out, camera.model_id);
    Write<uint64_t>(out, camera.width);
    Write<uint64_t>(out, camera.height);
    for (double p : camera.params) Write<double>(out, p);
  }
}

void WriteImagesBinary(std::ostream& out, const std::map<image_t, Image>& images) {
  Write<uint64_t>(out, images.size());
  for (const auto& [id, image] : images) {
    THROW_CHECK(image.name.find('\0') == std::string::npos) << "image name contains NUL";
    Write<uint32_t>(out, image.image_id);
    for (int k = 0; k < 4; ++k) Write<double>(out, image.qvec(k));
    for (int k = 0; k < 3; ++k) Write<double>(out, image.tvec(k));
    Write<uint32_t>(out, image.camera_id);
    out.write(image.name.c_str(), static_cast<std::streamsize>(image.name.size() + 1));
    Write<uint64_t>(out, image.points2D.size());
    for (const Point2D& p : image.points2D) {
      Write<double>(out, p.xy.x());
      Write<double>(out, p.xy.y());
      Write<uint64_t>(out, p.point3D_id);
    }
  }
}

void WritePoints3DBinary(std::ostream& out, const std::map<point3D_t, Point3D>& points3D) {
  Write<uint64_t>(out, points3D.size());
  for (const auto& [id, point] : points3D) {
    Write<uint64_t>(out, point.point3D_id);
    for (int k = 0; k < 3; ++k) Write<double>(out, point.xyz(k));
    for (int k = 0; k < 3; ++k) Write<uint8_t>(out, point.rgb(k));
    Write<double>(out, point.error);
    Write<uint64_t>(out, point.track.size());
    for (const TrackElement& el : point.track) {
      Write<uint32_t>(out, el.image_id);
      Write<uint32_t>(out, el.point2D_idx);
    }
  }
}

}  // namespace igev::io
