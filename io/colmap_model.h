// COLMAP sparse models: cameras, images, points3D in binary (.bin) and text (.txt) form.
//
// Binary layout (little-endian), from COLMAP's reconstruction_io_binary.cc:
//   cameras.bin  : u64 count; per camera: u32 camera_id, i32 model_id, u64 width, u64 height,
//                  f64 params[n(model)]
//   images.bin   : u64 count; per image: u32 image_id, f64 qw qx qy qz, f64 tx ty tz, u32 camera_id,
//                  NUL-terminated name, u64 num_points2D, num_points2D x (f64 x, f64 y, u64 point3D_id)
//                  (point3D_id == uint64 max means "no 3-D point"; the text format writes -1)
//   points3D.bin : u64 count; per point: u64 point3D_id, f64 x y z, u8 r g b, f64 error,
//                  u64 track_length, track_length x (u32 image_id, u32 point2D_idx)
// Text layout: the same fields, whitespace separated, '#' comment lines; images.txt has two lines per
// image (pose line, then "x y point3D_id" triples). Poses are world-to-camera with a Hamilton
// quaternion; the camera centre is -R^T t. Newer COLMAP (>= 3.12) may add rigs/frames files: ignored.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <iosfwd>
#include <map>
#include <string>
#include <vector>

namespace igev::io {

using camera_t = uint32_t;
using image_t = uint32_t;
using point3D_t = uint64_t;
constexpr point3D_t kInvalidPoint3DId = static_cast<point3D_t>(-1);

// COLMAP camera model ids and names (src/colmap/sensor/models.h).
enum class CameraModelId : int {
  kSimplePinhole = 0, kPinhole = 1, kSimpleRadial = 2, kRadial = 3, kOpenCV = 4, kOpenCVFisheye = 5,
  kFullOpenCV = 6, kFOV = 7, kSimpleRadialFisheye = 8, kRadialFisheye = 9, kThinPrismFisheye = 10,
  kRadTanThinPrismFisheye = 11, kSimpleDivision = 12, kDivision = 13, kSimpleFisheye = 14, kFisheye = 15,
  kEUCM = 16,
};

// Number of parameters of a model id; throws igev::Error for an unknown id.
int CameraModelNumParams(int model_id);
// "PINHOLE" etc.; throws for an unknown id / name.
std::string CameraModelName(int model_id);
int CameraModelIdFromName(const std::string& name);
bool IsKnownCameraModel(int model_id);

struct Camera {
  camera_t camera_id = 0;
  int model_id = static_cast<int>(CameraModelId::kPinhole);
  uint64_t width = 0;
  uint64_t height = 0;
  std::vector<double> params;  // COLMAP order, e.g. PINHOLE: fx fy cx cy; SIMPLE_PINHOLE: f cx cy

  // True for SIMPLE_PINHOLE and PINHOLE (no distortion).
  bool IsPinhole() const;
  // 3x3 intrinsics for pinhole-like models (distortion ignored); COLMAP's pixel convention
  // (top-left pixel centre at 0.5, 0.5) is kept as stored.
  Eigen::Matrix3d K() const;
};

struct Point2D {
  Eigen::Vector2d xy = Eigen::Vector2d::Zero();
  point3D_t point3D_id = kInvalidPoint3DId;
};

struct Image {
  image_t image_id = 0;
  Eigen::Vector4d qvec = Eigen::Vector4d(1, 0, 0, 0);  // qw qx qy qz, world-to-camera rotation
  Eigen::Vector3d tvec = Eigen::Vector3d::Zero();      // world-to-camera translation
  camera_t camera_id = 0;
  std::string name;
  std::vector<Point2D> points2D;

  Eigen::Matrix3d R() const;                 // world-to-camera rotation
  Eigen::Matrix4d WorldToCamera() const;     // [R t; 0 1]
  Eigen::Vector3d ProjectionCenter() const;  // -R^T t
};

struct TrackElement {
  image_t image_id = 0;
  uint32_t point2D_idx = 0;
};

struct Point3D {
  point3D_t point3D_id = 0;
  Eigen::Vector3d xyz = Eigen::Vector3d::Zero();
  Eigen::Matrix<uint8_t, 3, 1> rgb = Eigen::Matrix<uint8_t, 3, 1>::Zero();
  double error = 0;
  std::vector<TrackElement> track;
};

struct SparseModel {
  std::map<camera_t, Camera> cameras;
  std::map<image_t, Image> images;
  std::map<point3D_t, Point3D> points3D;

  // Throws DataError if an image names a missing camera, a track names a missing image or an
  // out-of-range 2-D point, or a camera has the wrong parameter count.
  void Validate(const std::string& source) const;
  const Image* FindImageByName(const std::string& name) const;
};

// Reads a model folder: prefers .bin when both exist, falls back to .txt. `path` may be the folder
// containing cameras.* or a workspace with sparse/ or sparse/0/. Throws DataError naming the file.
SparseModel ReadSparseModel(const std::string& path);
// Resolves the model folder the same way ReadSparseModel does (sparse/0, sparse, or path itself).
std::string FindSparseModelDir(const std::string& path);
void WriteSparseModelBinary(const std::string& dir, const SparseModel& model);
void WriteSparseModelText(const std::string& dir, const SparseModel& model);

// Per-file readers and writers; `source` names the stream in error messages.
std::map<camera_t, Camera> ReadCamerasBinary(std::istream& in, const std::string& source);
std::map<camera_t, Camera> ReadCamerasText(std::istream& in, const std::string& source);
std::map<image_t, Image> ReadImagesBinary(std::istream& in, const std::string& source);
std::map<image_t, Image> ReadImagesText(std::istream& in, const std::string& source);
std::map<point3D_t, Point3D> ReadPoints3DBinary(std::istream& in, const std::string& source);
std::map<point3D_t, Point3D> ReadPoints3DText(std::istream& in, const std::string& source);
std::map<camera_t, Camera> ReadCamerasBinary(const std::string& path);
std::map<camera_t, Camera> ReadCamerasText(const std::string& path);
std::map<image_t, Image> ReadImagesBinary(const std::string& path);
std::map<image_t, Image> ReadImagesText(const std::string& path);
std::map<point3D_t, Point3D> ReadPoints3DBinary(const std::string& path);
std::map<point3D_t, Point3D> ReadPoints3DText(const std::string& path);

void WriteCamerasBinary(std::ostream& out, const std::map<camera_t, Camera>& cameras);
void WriteCamerasText(std::ostream& out, const std::map<camera_t, Camera>& cameras);
void WriteImagesBinary(std::ostream& out, const std::map<image_t, Image>& images);
void WriteImagesText(std::ostream& out, const std::map<image_t, Image>& images);
void WritePoints3DBinary(std::ostream& out, const std::map<point3D_t, Point3D>& points3D);
void WritePoints3DText(std::ostream& out, const std::map<point3D_t, Point3D>& points3D);

}  // namespace igev::io
