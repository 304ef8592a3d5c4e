#include "tests/fuzz/fuzz_targets.h"

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <sstream>

#include "eval/alignment/reference_cameras.h"
#include "eval/mat_reader.h"
#include "io/stereo_datasets.h"
#include "io/base/check.h"
#include "io/base/logging.h"
#include "io/checkpoint/pickle_vm.h"
#include "io/checkpoint/torch_archive.h"
#include "io/checkpoint/zip_archive.h"
#include "io/colmap_model.h"
#include "io/depth_io.h"
#include "io/mvsnet_io.h"
#include "io/point_cloud.h"

// A broken promise of a reader about an input it accepted: print and abort, so that libFuzzer keeps
// the input and the regression test dies loudly (never swallowed as an "expected" DataError).
#define FUZZ_CHECK(cond)                                                                        \
  do {                                                                                          \
    if (!(cond)) {                                                                              \
      std::fprintf(stderr, "FUZZ_CHECK failed at %s:%d: %s\n", __FILE__, __LINE__, #cond);      \
      std::abort();                                                                             \
    }                                                                                           \
  } while (0)

namespace igev::fuzz {
namespace {

constexpr const char* kSource = "fuzz-input";

std::string AsString(const uint8_t* data, size_t size) {
  return std::string(reinterpret_cast<const char*>(data), size);
}

// Re-reading what a writer produced from an accepted input must succeed: a DataError there means
// the reader and the writer disagree about the format.
template <typename F>
auto MustParse(F&& read) -> decltype(read()) {
  try {
    return read();
  } catch (const DataError& e) {
    std::fprintf(stderr, "round trip rejected: %s\n", e.what());
    std::abort();
  }
}

bool SameBytes(const cv::Mat& a, const cv::Mat& b) {
  if (a.type() != b.type() || a.size() != b.size()) return false;
  const cv::Mat ca = a.isContinuous() ? a : a.clone();
  const cv::Mat cb = b.isContinuous() ? b : b.clone();
  return std::memcmp(ca.data, cb.data, ca.total() * ca.elemSize()) == 0;
}

// ---- COLMAP sparse model ----

// Binary readers: read, write, read again; the second write must equal the first (the binary
// format is lossless, so reading is the exact inverse of writing on anything the reader accepts).
template <typename Map>
void ColmapBinaryRoundTrip(const Map& first, Map (*read)(std::istream&, const std::string&),
                           void (*write)(std::ostream&, const Map&)) {
  std::ostringstream out1;
  write(out1, first);
  std::istringstream in2(out1.str());
  const Map second = MustParse([&] { return read(in2, "round-trip"); });
  FUZZ_CHECK(second.size() == first.size());
  std::ostringstream out2;
  write(out2, second);
  FUZZ_CHECK(out1.str() == out2.str());
}

void ColmapCamerasBinary(const uint8_t* data, size_t size) {
  std::istringstream in(AsString(data, size));
  const auto cameras = io::ReadCamerasBinary(in, kSource);
  io::SparseModel model;
  model.cameras = cameras;
  model.Validate(kSource);  // throws DataError only
  for (const auto& [id, camera] : cameras) {
    FUZZ_CHECK(io::IsKnownCameraModel(camera.model_id));
    FUZZ_CHECK(static_cast<int>(camera.params.size()) == io::CameraModelNumParams(camera.model_id));
    (void)camera.K();
  }
  ColmapBinaryRoundTrip(cameras, &io::ReadCamerasBinary, &io::WriteCamerasBinary);
}

void ColmapCamerasText(const uint8_t* data, size_t size) {
  std::istringstream in(AsString(data, size));
  const auto cameras = io::ReadCamerasText(in, kSource);
  for (const auto& [id, camera] : cameras) {
    FUZZ_CHECK(io::IsKnownCameraModel(camera.model_id));
    FUZZ_CHECK(static_cast<int>(camera.params.size()) == io::CameraModelNumParams(camera.model_id));
  }
  std::ostringstream out;
  io::WriteCamerasText(out, cameras);
  std::istringstream in2(out.str());
  FUZZ_CHECK(MustParse([&] { return io::ReadCamerasText(in2, "round-trip"); }).size() == cameras.size());
}

void ColmapImagesBinary(const uint8_t* data, size_t size) {
  std::istringstream in(AsString(data, size));
  const auto images = io::ReadImagesBinary(in, kSource);
  for (const auto& [id, image] : images) {
    (void)image.ProjectionCenter();
  }
  ColmapBinaryRoundTrip(images, &io::ReadImagesBinary, &io::WriteImagesBinary);
}

void ColmapImagesText(const uint8_t* data, size_t size) {
  std::istringstream in(AsString(data, size));
  const auto images = io::ReadImagesText(in, kSource);
  std::ostringstream out;
  io::WriteImagesText(out, images);
  std::istringstream in2(out.str());
  const auto again = MustParse([&] { return io::ReadImagesText(in2, "round-trip"); });
  FUZZ_CHECK(again.size() == images.size());
  for (const auto& [id, image] : images) {
    FUZZ_CHECK(again.count(id) == 1 && again.at(id).points2D.size() == image.points2D.size());
  }
}

void ColmapPoints3DBinary(const uint8_t* data, size_t size) {
  std::istringstream in(AsString(data, size));
  const auto points = io::ReadPoints3DBinary(in, kSource);
  ColmapBinaryRoundTrip(points, &io::ReadPoints3DBinary, &io::WritePoints3DBinary);
}

void ColmapPoints3DText(const uint8_t* data, size_t size) {
  std::istringstream in(AsString(data, size));
  const auto points = io::ReadPoints3DText(in, kSource);
  std::ostringstream out;
  io::WritePoints3DText(out, points);
  std::istringstream in2(out.str());
  const auto again = MustParse([&] { return io::ReadPoints3DText(in2, "round-trip"); });
  FUZZ_CHECK(again.size() == points.size());
}

// ---- PLY ----

void PlyCloud(const uint8_t* data, size_t size) {
  std::istringstream in(AsString(data, size));
  const io::PointCloud cloud = io::ReadPointCloudPly(in, kSource);
  FUZZ_CHECK(cloud.size() > 0);
  FUZZ_CHECK(cloud.normals.empty() || cloud.normals.size() == cloud.points.size());
  FUZZ_CHECK(cloud.colors.empty() || cloud.colors.size() == cloud.points.size());
  for (bool binary : {true, false}) {
    std::ostringstream out;
    io::WritePointCloudPly(out, cloud, binary);
    std::istringstream in2(out.str());
    const io::PointCloud again = MustParse([&] { return io::ReadPointCloudPly(in2, "round-trip"); });
    FUZZ_CHECK(again.size() == cloud.size());
    FUZZ_CHECK(again.colors == cloud.colors);
    if (binary) {
      FUZZ_CHECK(std::memcmp(again.points.data(), cloud.points.data(), cloud.size() * sizeof(cloud.points[0])) == 0);
    }
  }
}

void PlyMesh(const uint8_t* data, size_t size) {
  std::istringstream in(AsString(data, size));
  const io::TriangleMesh mesh = io::ReadTriangleMeshPly(in, kSource);
  const int n = static_cast<int>(mesh.vertices.size());
  for (const Eigen::Vector3i& t : mesh.triangles) {
    for (int k = 0; k < 3; ++k) FUZZ_CHECK(t[k] >= 0 && t[k] < n);
  }
  std::ostringstream out;
  io::WriteTriangleMeshPly(out, mesh, /*binary=*/true);
  std::istringstream in2(out.str());
  const io::TriangleMesh again = MustParse([&] { return io::ReadTriangleMeshPly(in2, "round-trip"); });
  FUZZ_CHECK(again.vertices.size() == mesh.vertices.size());
  FUZZ_CHECK(again.triangles == mesh.triangles);
}

// ---- Depth maps ----

void FloatMapRoundTrip(const cv::Mat& map, void (*write)(std::ostream&, const cv::Mat&),
                       cv::Mat (*read)(std::istream&, const std::string&)) {
  FUZZ_CHECK(map.depth() == CV_32F);
  FUZZ_CHECK(map.rows > 0 && map.cols > 0);
  std::ostringstream out;
  write(out, map);
  std::istringstream in2(out.str());
  const cv::Mat again = MustParse([&] { return read(in2, "round-trip"); });
  FUZZ_CHECK(SameBytes(map, again));
}

void Pfm(const uint8_t* data, size_t size) {
  std::istringstream in(AsString(data, size));
  const cv::Mat map = io::ReadPfm(in, kSource);
  FUZZ_CHECK(map.channels() == 1 || map.channels() == 3);
  FloatMapRoundTrip(map, &io::WritePfm, &io::ReadPfm);
}

void ColmapArray(const uint8_t* data, size_t size) {
  std::istringstream in(AsString(data, size));
  const cv::Mat map = io::ReadColmapArray(in, kSource);
  FloatMapRoundTrip(map, &io::WriteColmapArray, &io::ReadColmapArray);
}

// ---- MVSNet ----

void MvsnetCam(const uint8_t* data, size_t size) {
  std::istringstream in(AsString(data, size));
  const io::MvsnetCamera camera = io::ReadMvsnetCamera(in, kSource);
  FUZZ_CHECK(!camera.depth_tokens.empty());
  (void)camera.depth_min();
  (void)camera.depth_max();
  std::ostringstream out;
  io::WriteMvsnetCamera(out, camera);
  std::istringstream in2(out.str());
  const io::MvsnetCamera again = MustParse([&] { return io::ReadMvsnetCamera(in2, "round-trip"); });
  FUZZ_CHECK(again.depth_tokens.size() == camera.depth_tokens.size());
}

void MvsnetPair(const uint8_t* data, size_t size) {
  std::istringstream in(AsString(data, size));
  const std::vector<io::ViewPair> pairs = io::ReadPairFile(in, kSource);
  int max_id = 0;
  for (const io::ViewPair& pair : pairs) {
    FUZZ_CHECK(pair.ref_id >= 0);
    max_id = std::max(max_id, pair.ref_id);
    for (const auto& [id, score] : pair.sources) {
      FUZZ_CHECK(id >= 0 && id != pair.ref_id);
      max_id = std::max(max_id, id);
    }
  }
  if (max_id < (1 << 30)) io::CheckPairIds(pairs, max_id + 1, kSource);  // must pass: all ids < max_id + 1
  std::ostringstream out;
  io::WritePairFile(out, pairs);
  std::istringstream in2(out.str());
  const auto again = MustParse([&] { return io::ReadPairFile(in2, "round-trip"); });
  FUZZ_CHECK(again.size() == pairs.size());
  for (size_t i = 0; i < pairs.size(); ++i) {
    FUZZ_CHECK(again[i].ref_id == pairs[i].ref_id && again[i].sources.size() == pairs[i].sources.size());
  }
}

// ---- PyTorch checkpoints ----

// Every tensor the reader returns must lie inside its storage; consumers index it without checks.
void CheckTensors(const ckpt::NamedTensors& tensors) {
  for (const auto& [name, t] : tensors) {
    FUZZ_CHECK(t.storage != nullptr);
    FUZZ_CHECK(t.sizes.size() == t.strides.size());
    FUZZ_CHECK(t.storage_offset >= 0);
    int64_t numel = 1;
    uint64_t last = static_cast<uint64_t>(t.storage_offset);
    for (size_t d = 0; d < t.sizes.size(); ++d) {
      FUZZ_CHECK(t.sizes[d] >= 0 && t.strides[d] >= 0);
      numel *= t.sizes[d];
      if (t.sizes[d] > 0) last += static_cast<uint64_t>(t.sizes[d] - 1) * static_cast<uint64_t>(t.strides[d]);
    }
    if (numel > 0) {
      FUZZ_CHECK((last + 1) * ckpt::ElementSize(t.dtype) <= t.storage->size());
      // Touch the first and last element, so ASan sees an out-of-bounds view.
      volatile uint8_t first = (*t.storage)[static_cast<size_t>(t.storage_offset) * ckpt::ElementSize(t.dtype)];
      volatile uint8_t end = (*t.storage)[(last + 1) * ckpt::ElementSize(t.dtype) - 1];
      (void)first;
      (void)end;
    }
  }
}

void CheckpointStateDict(const uint8_t* data, size_t size) {
  const std::vector<uint8_t> bytes(data, data + size);
  try {
    CheckTensors(ckpt::ReadStateDict(bytes, kSource));
  } catch (const DataError&) {
  }
  CheckTensors(ckpt::ReadTensorDict(bytes, kSource));
}

void CheckpointZip(const uint8_t* data, size_t size) {
  const ckpt::internal::ZipReader zip(data, size, kSource);
  bool any_rejected = false;
  for (size_t i = 0; i < zip.entries().size(); ++i) {
    const ckpt::internal::ZipEntry& entry = zip.entries()[i];
    FUZZ_CHECK(zip.Find(entry.name) >= 0);
    try {
      const ckpt::internal::ZipReader::Span span = zip.EntryData(static_cast<int>(i), /*check_crc=*/true);
      FUZZ_CHECK(span.data >= data && span.size <= size && span.data + span.size <= data + size);
      FUZZ_CHECK(span.size == entry.uncompressed_size);
      if (span.size > 0) {
        volatile uint8_t last = span.data[span.size - 1];
        (void)last;
      }
    } catch (const DataError&) {
      any_rejected = true;  // a bad entry does not make the directory unusable
    }
  }
  if (any_rejected) THROW_DATA_ERROR(kSource) << "some entries were rejected";
}

// The pickle VM alone, on a data.pkl stream: storages resolve to zero bytes of the requested size
// (bounded, as the zip entry size bounds them in a real archive).
void CheckpointPickle(const uint8_t* data, size_t size) {
  ckpt::internal::Unpickler unpickler(kSource, "data.pkl",
                                      [](const std::string& key, ckpt::ScalarType dtype, int64_t numel) {
                                        const size_t element = ckpt::ElementSize(dtype);
                                        if (numel < 0 || static_cast<uint64_t>(numel) > (uint64_t{1} << 22) / element) {
                                          THROW_DATA_ERROR(kSource) << "storage " << key << " too large for the fuzzer";
                                        }
                                        return std::make_shared<const std::vector<uint8_t>>(
                                            static_cast<size_t>(numel) * element, uint8_t{0});
                                      });
  const ckpt::internal::Value* root = unpickler.Load(data, size);
  FUZZ_CHECK(root != nullptr);
  if (root->kind == ckpt::internal::ValueKind::kDict) {
    ckpt::NamedTensors tensors;
    for (const auto& [key, value] : root->dict) {
      if (value->kind == ckpt::internal::ValueKind::kTensor) tensors.emplace_back(key->text, value->tensor);
    }
    CheckTensors(tensors);
  }
}

// ---- MATLAB .mat (libmatio: the stream overloads go through a temporary file) ----

void MatFile(const uint8_t* data, size_t size) {
  const std::string bytes = AsString(data, size);
  bool parsed = false;
  try {
    std::istringstream in(bytes);
    const eval::DtuObsMask obs = eval::ReadDtuObsMask(in, kSource);
    FUZZ_CHECK(obs.mask.size() == static_cast<size_t>(obs.dims.cast<int64_t>().prod()));
    FUZZ_CHECK(obs.res > 0);
    (void)obs.At(obs.dims[0] - 1, obs.dims[1] - 1, obs.dims[2] - 1);
    parsed = true;
  } catch (const DataError&) {
  }
  // An ObsMask file makes this fail on the missing variable (the message lists the ones present).
  std::istringstream in(bytes);
  try {
    const Eigen::Vector4d plane = eval::ReadDtuPlane(in, kSource);
    FUZZ_CHECK(plane.allFinite());
  } catch (const DataError&) {
    if (!parsed) throw;
  }
}

// ---- Stereo and reference cameras ----

// calib.txt (2014 / ETH3D), else the v2 info.txt; parsed if either reader accepts the input.
void MiddleburyCalib(const uint8_t* data, size_t size) {
  const std::string bytes = AsString(data, size);
  try {
    std::istringstream in(bytes);
    const io::MiddleburyCalib calib = io::ReadBenchmarkCalib(in, kSource);
    FUZZ_CHECK(calib.width > 0 && calib.height > 0 && calib.baseline > 0);
    return;
  } catch (const DataError&) {
  }
  std::istringstream in(bytes);
  (void)io::ReadMiddleburyV2Info(in, kSource);
}

void MiddleburyPar(const uint8_t* data, size_t size) {
  std::istringstream in(AsString(data, size));
  const std::vector<align::ReferenceCamera> cameras = align::ReadMiddleburyPar(in, kSource);
  for (const align::ReferenceCamera& camera : cameras) {
    (void)align::MatchKey(camera.name);
    (void)camera.Center();
  }
}

void StrechaCamera(const uint8_t* data, size_t size) {
  std::istringstream in(AsString(data, size));
  const align::ReferenceCamera camera = align::ReadStrechaCamera(in, kSource, "0000.png");
  FUZZ_CHECK(camera.width > 0 && camera.height > 0);
  FUZZ_CHECK(camera.K.allFinite() && camera.R.allFinite() && camera.t.allFinite());
}

}  // namespace

const std::vector<FuzzTarget>& AllTargets() {
  static const std::vector<FuzzTarget> targets = {
      {"colmap_cameras_bin", &ColmapCamerasBinary},
      {"colmap_cameras_txt", &ColmapCamerasText},
      {"colmap_images_bin", &ColmapImagesBinary},
      {"colmap_images_txt", &ColmapImagesText},
      {"colmap_points3d_bin", &ColmapPoints3DBinary},
      {"colmap_points3d_txt", &ColmapPoints3DText},
      {"ply_cloud", &PlyCloud},
      {"ply_mesh", &PlyMesh},
      {"pfm", &Pfm},
      {"colmap_array", &ColmapArray},
      {"mvsnet_cam", &MvsnetCam},
      {"mvsnet_pair", &MvsnetPair},
      {"checkpoint", &CheckpointStateDict},
      {"checkpoint_zip", &CheckpointZip},
      {"checkpoint_pickle", &CheckpointPickle},
      {"mat", &MatFile},
      {"middlebury_calib", &MiddleburyCalib},
      {"middlebury_par", &MiddleburyPar},
      {"strecha_camera", &StrechaCamera},
  };
  return targets;
}

const FuzzTarget* FindTarget(const std::string& name) {
  for (const FuzzTarget& target : AllTargets()) {
    if (name == target.name) return &target;
  }
  return nullptr;
}

bool RunInput(const FuzzTarget& target, const uint8_t* data, size_t size) {
  try {
    target.run(data, size);
    return true;
  } catch (const DataError&) {
    return false;
  }
}

void QuietLogging() { SetLogLevel(LogLevel::kError); }

}  // namespace igev::fuzz
