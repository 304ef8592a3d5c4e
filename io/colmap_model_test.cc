#include "io/colmap_model.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <sstream>

#include "io/base/check.h"
#include "io/base/file_util.h"
#include "tests/testing.h"

namespace igev::io {
namespace {

using igev::testing::ExpectDataError;

// A small consistent model: two cameras of different models, three images, four points.
SparseModel MakeModel() {
  SparseModel model;
  Camera pinhole;
  pinhole.camera_id = 1;
  pinhole.model_id = static_cast<int>(CameraModelId::kPinhole);
  pinhole.width = 640;
  pinhole.height = 480;
  pinhole.params = {500.25, 501.5, 320.125, 240.0625};
  Camera opencv;
  opencv.camera_id = 7;
  opencv.model_id = static_cast<int>(CameraModelId::kOpenCV);
  opencv.width = 1920;
  opencv.height = 1080;
  opencv.params = {1000.0 / 3.0, 1001, 960, 540, 0.01, -0.002, 1e-4, -1e-5};
  model.cameras = {{1, pinhole}, {7, opencv}};

  for (image_t id : {2u, 3u, 9u}) {
    Image image;
    image.image_id = id;
    const Eigen::Quaterniond q = Eigen::Quaterniond(Eigen::AngleAxisd(0.1 * id, Eigen::Vector3d(0.3, 1, 0.2).normalized()));
    image.qvec = Eigen::Vector4d(q.w(), q.x(), q.y(), q.z());
    image.tvec = Eigen::Vector3d(0.1 * id, -0.7, 3.0 + id / 7.0);
    image.camera_id = id == 9 ? 7 : 1;
    image.name = id == 3 ? "sub dir/with space.jpg" : "img_" + std::to_string(id) + ".png";
    for (int k = 0; k < 3; ++k) {
      Point2D p;
      p.xy = Eigen::Vector2d(10.5 + k * 100.25, 20.75 + id);
      p.point3D_id = k == 2 ? kInvalidPoint3DId : static_cast<point3D_t>(100 + k);
      image.points2D.push_back(p);
    }
    model.images[id] = image;
  }
  model.images[9].points2D.clear();  // an image without observations

  for (point3D_t id : {point3D_t{100}, point3D_t{101}, point3D_t{5000000000ull}}) {
    Point3D point;
    point.point3D_id = id;
    point.xyz = Eigen::Vector3d(0.1 * (id % 7), -1.0 / 3.0, 4.5);
    point.rgb = Eigen::Matrix<uint8_t, 3, 1>(static_cast<uint8_t>(id % 256), 0, 255);
    point.error = 0.375;
    if (id < 1000) point.track = {{2, static_cast<uint32_t>(id - 100)}, {3, static_cast<uint32_t>(id - 100)}};
    model.points3D[id] = point;
  }
  return model;
}

void ExpectEqualModels(const SparseModel& a, const SparseModel& b) {
  ASSERT_EQ(a.cameras.size(), b.cameras.size());
  for (const auto& [id, ca] : a.cameras) {
    const Camera& cb = b.cameras.at(id);
    EXPECT_EQ(ca.camera_id, cb.camera_id);
    EXPECT_EQ(ca.model_id, cb.model_id);
    EXPECT_EQ(ca.width, cb.width);
    EXPECT_EQ(ca.height, cb.height);
    EXPECT_EQ(ca.params, cb.params);  // exact: text uses round-trip formatting
  }
  ASSERT_EQ(a.images.size(), b.images.size());
  for (const auto& [id, ia] : a.images) {
    const Image& ib = b.images.at(id);
    EXPECT_EQ(ia.qvec, ib.qvec);
    EXPECT_EQ(ia.tvec, ib.tvec);
    EXPECT_EQ(ia.camera_id, ib.camera_id);
    EXPECT_EQ(ia.name, ib.name);
    ASSERT_EQ(ia.points2D.size(), ib.points2D.size());
    for (size_t k = 0; k < ia.points2D.size(); ++k) {
      EXPECT_EQ(ia.points2D[k].xy, ib.points2D[k].xy);
      EXPECT_EQ(ia.points2D[k].point3D_id, ib.points2D[k].point3D_id);
    }
  }
  ASSERT_EQ(a.points3D.size(), b.points3D.size());
  for (const auto& [id, pa] : a.points3D) {
    const Point3D& pb = b.points3D.at(id);
    EXPECT_EQ(pa.xyz, pb.xyz);
    EXPECT_EQ(pa.rgb, pb.rgb);
    EXPECT_EQ(pa.error, pb.error);
    ASSERT_EQ(pa.track.size(), pb.track.size());
    for (size_t k = 0; k < pa.track.size(); ++k) {
      EXPECT_EQ(pa.track[k].image_id, pb.track[k].image_id);
      EXPECT_EQ(pa.track[k].point2D_idx, pb.track[k].point2D_idx);
    }
  }
}

void WriteText(const std::string& path, const std::string& content) {
  std::ofstream out(path, std::ios::binary);
  out << content;
}

TEST(CameraModels, TableMatchesColmap) {
  const std::vector<std::pair<std::string, int>> expected = {
      {"SIMPLE_PINHOLE", 3}, {"PINHOLE", 4}, {"SIMPLE_RADIAL", 4}, {"RADIAL", 5}, {"OPENCV", 8},
      {"OPENCV_FISHEYE", 8}, {"FULL_OPENCV", 12}, {"FOV", 5}, {"SIMPLE_RADIAL_FISHEYE", 4},
      {"RADIAL_FISHEYE", 5}, {"THIN_PRISM_FISHEYE", 12}, {"RAD_TAN_THIN_PRISM_FISHEYE", 16},
      {"SIMPLE_DIVISION", 4}, {"DIVISION", 5}, {"SIMPLE_FISHEYE", 3}, {"FISHEYE", 4}, {"EUCM", 6}};
  for (int id = 0; id < static_cast<int>(expected.size()); ++id) {
    EXPECT_TRUE(IsKnownCameraModel(id));
    EXPECT_EQ(CameraModelName(id), expected[id].first);
    EXPECT_EQ(CameraModelNumParams(id), expected[id].second);
    EXPECT_EQ(CameraModelIdFromName(expected[id].first), id);
  }
  EXPECT_FALSE(IsKnownCameraModel(-1));
  EXPECT_FALSE(IsKnownCameraModel(17));
  try {
    CameraModelNumParams(17);
    ADD_FAILURE();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("17"), std::string::npos);
  }
  EXPECT_THROW(CameraModelIdFromName("PINHOLEX"), Error);
}

TEST(CameraModels, IntrinsicsMatrix) {
  Camera cam;
  cam.model_id = static_cast<int>(CameraModelId::kSimpleRadial);
  cam.params = {1200, 1515.5, 1003, -0.05};
  const Eigen::Matrix3d K = cam.K();
  EXPECT_EQ(K(0, 0), 1200);
  EXPECT_EQ(K(1, 1), 1200);
  EXPECT_EQ(K(0, 2), 1515.5);
  EXPECT_EQ(K(1, 2), 1003);
  EXPECT_FALSE(cam.IsPinhole());
  cam.model_id = static_cast<int>(CameraModelId::kPinhole);
  EXPECT_TRUE(cam.IsPinhole());
  EXPECT_EQ(cam.K()(1, 1), 1515.5);
  cam.params.pop_back();
  EXPECT_THROW(cam.K(), Error);
}

TEST(Image, PoseConventions) {
  Image image;
  const Eigen::Quaterniond q(Eigen::AngleAxisd(0.5, Eigen::Vector3d::UnitY()));
  image.qvec = Eigen::Vector4d(q.w(), q.x(), q.y(), q.z());
  image.tvec = Eigen::Vector3d(1, 2, 3);
  EXPECT_LT((image.R() - q.toRotationMatrix()).norm(), 1e-12);
  // The projection centre maps to the camera origin.
  const Eigen::Vector3d c = image.ProjectionCenter();
  EXPECT_LT((image.R() * c + image.tvec).norm(), 1e-12);
  const Eigen::Matrix4d T = image.WorldToCamera();
  EXPECT_LT((T.topLeftCorner<3, 3>() * c + T.topRightCorner<3, 1>()).norm(), 1e-12);
  EXPECT_EQ(T(3, 3), 1.0);
}

TEST(SparseModelIo, BinaryRoundTripInMemory) {
  const SparseModel model = MakeModel();
  model.Validate("model");
  std::stringstream cams, images, points;
  WriteCamerasBinary(cams, model.cameras);
  WriteImagesBinary(images, model.images);
  WritePoints3DBinary(points, model.points3D);
  SparseModel back;
  back.cameras = ReadCamerasBinary(cams, "cams");
  back.images = ReadImagesBinary(images, "images");
  back.points3D = ReadPoints3DBinary(points, "points");
  ExpectEqualModels(model, back);
}

TEST(SparseModelIo, TextRoundTripInMemory) {
  const SparseModel model = MakeModel();
  std::stringstream cams, images, points;
  WriteCamerasText(cams, model.cameras);
  WriteImagesText(images, model.images);
  WritePoints3DText(points, model.points3D);
  EXPECT_NE(images.str().find(" -1"), std::string::npos);  // invalid point3D id written as -1
  SparseModel back;
  back.cameras = ReadCamerasText(cams, "cams");
  back.images = ReadImagesText(images, "images");
  back.points3D = ReadPoints3DText(points, "points");
  ExpectEqualModels(model, back);
}

TEST(SparseModelIo, FolderResolutionAndFormatPreference) {
  const std::string root = testing::CreateTestDir("colmap_folders");
  const SparseModel model = MakeModel();
  // Text only, in <root>/sparse/0.
  const std::string model_dir = JoinPath(JoinPath(root, "sparse"), "0");
  WriteSparseModelText(model_dir, model);
  EXPECT_EQ(FindSparseModelDir(root), model_dir);
  ExpectEqualModels(model, ReadSparseModel(root));
  // Add a binary model that differs: .bin must win.
  SparseModel other = model;
  other.cameras.at(1).params[0] = 777;
  WriteSparseModelBinary(model_dir, other);
  EXPECT_EQ(ReadSparseModel(model_dir).cameras.at(1).params[0], 777);
  // Newer COLMAP's rigs/frames files are ignored, whatever they contain.
  WriteText(JoinPath(model_dir, "rigs.bin"), "opaque");
  WriteText(JoinPath(model_dir, "frames.txt"), "# frames\n1 2 3\n");
  EXPECT_EQ(ReadSparseModel(JoinPath(root, "sparse")).images.size(), 3u);
  ExpectDataError([&] { ReadSparseModel(JoinPath(root, "nothing_here")); }, "does not exist");
  const std::string empty = testing::CreateTestDir("colmap_empty");
  ExpectDataError([&] { ReadSparseModel(empty); }, "no COLMAP model");
  // A model folder with cameras but no images.
  WriteSparseModelText(empty, model);
  std::filesystem::remove(JoinPath(empty, "images.txt"));
  ExpectDataError([&] { ReadSparseModel(empty); }, "images");
}

TEST(SparseModelIo, ReadsStatueModel) {
  IGEV_SHARED_OR_SKIP(dir, "data/colmap-small-statue-dense0");
  // The workspace root resolves to its sparse/ folder.
  const SparseModel model = ReadSparseModel(dir);
  ASSERT_EQ(model.images.size(), 23u);
  ASSERT_EQ(model.points3D.size(), 1443u);
  ASSERT_EQ(model.cameras.size(), 23u);  // one camera per image after undistortion
  for (const auto& [id, camera] : model.cameras) {
    EXPECT_EQ(camera.model_id, static_cast<int>(CameraModelId::kPinhole));
    EXPECT_TRUE(camera.IsPinhole());
    EXPECT_GT(camera.width, 900u);
    EXPECT_LT(camera.width, 1100u);
  }
  ASSERT_NE(model.FindImageByName("DSC_5283.jpg"), nullptr);
  EXPECT_EQ(model.FindImageByName("nope.jpg"), nullptr);
  for (const auto& [id, image] : model.images) {
    IGEV_SHARED_OR_SKIP(img, "data/colmap-small-statue-dense0/images/" + image.name);
    EXPECT_NEAR(image.qvec.norm(), 1.0, 1e-6);
  }
  // The poses, intrinsics and observations must agree: reproject every track element.
  std::vector<double> errors;
  size_t behind = 0;
  for (const auto& [id, point] : model.points3D) {
    EXPECT_GE(point.track.size(), 2u);
    for (const TrackElement& el : point.track) {
      const Image& image = model.images.at(el.image_id);
      const Eigen::Vector3d in_cam = image.R() * point.xyz + image.tvec;
      behind += in_cam.z() <= 0;
      const Eigen::Vector3d uv = model.cameras.at(image.camera_id).K() * in_cam;
      const Eigen::Vector2d observed = image.points2D.at(el.point2D_idx).xy;
      EXPECT_EQ(image.points2D[el.point2D_idx].point3D_id, id);
      errors.push_back((uv.hnormalized() - observed).norm());
    }
  }
  EXPECT_EQ(behind, 0u);
  std::sort(errors.begin(), errors.end());
  EXPECT_LT(errors[errors.size() / 2], 1.0) << "median reprojection error (px)";
  EXPECT_LT(errors[errors.size() * 95 / 100], 4.0);

  // Writing and reading back both formats keeps the real model intact.
  const std::string out = testing::CreateTestDir("colmap_statue");
  WriteSparseModelBinary(JoinPath(out, "bin"), model);
  WriteSparseModelText(JoinPath(out, "txt"), model);
  ExpectEqualModels(model, ReadSparseModel(JoinPath(out, "bin")));
  ExpectEqualModels(model, ReadSparseModel(JoinPath(out, "txt")));
  // Our binary output is byte-identical to COLMAP's (points3D only up to record order: COLMAP
  // writes its hash-map order, we write by id).
  auto bytes = [&](const std::string& folder, const char* name) { return ReadFileBytes(JoinPath(folder, name)); };
  const std::string ours = JoinPath(out, "bin"), theirs = JoinPath(dir, "sparse");
  EXPECT_EQ(bytes(ours, "cameras.bin"), bytes(theirs, "cameras.bin"));
  EXPECT_EQ(bytes(ours, "images.bin"), bytes(theirs, "images.bin"));
  EXPECT_EQ(bytes(ours, "points3D.bin").size(), bytes(theirs, "points3D.bin").size());
}

TEST(SparseModelIo, ReadsDistortedStatueModel) {
  IGEV_SHARED_OR_SKIP(dir, "data/colmap-small-statue-dense0/sparse_distorted_original");
  const SparseModel model = ReadSparseModel(dir);
  ASSERT_EQ(model.images.size(), 23u);
  EXPECT_EQ(model.points3D.size(), 1443u);
  for (const auto& [id, camera] : model.cameras) {
    EXPECT_EQ(CameraModelName(camera.model_id), "SIMPLE_RADIAL");
    EXPECT_EQ(camera.width, 3031u);
    EXPECT_EQ(camera.height, 2006u);
    EXPECT_EQ(camera.params.size(), 4u);
    EXPECT_FALSE(camera.IsPinhole());
  }
}

std::string CameraBytes(int model_id, int num_params, uint64_t count = 1) {
  std::string bytes;
  auto put = [&](const auto& v) { bytes.append(reinterpret_cast<const char*>(&v), sizeof(v)); };
  put(count);
  put(uint32_t{1});
  put(int32_t{model_id});
  put(uint64_t{100});
  put(uint64_t{80});
  for (int i = 0; i < num_params; ++i) put(double{50.0 + i});
  return bytes;
}

TEST(SparseModelIo, BadBinaryInput) {
  auto cams = [](const std::string& bytes) {
    std::istringstream in(bytes);
    return ReadCamerasBinary(in, "cameras.bin");
  };
  EXPECT_EQ(cams(CameraBytes(1, 4)).size(), 1u);
  ExpectDataError([&] { cams(CameraBytes(17, 4)); }, "unknown camera model id 17");
  ExpectDataError([&] { cams(CameraBytes(-3, 4)); }, "unknown camera model id -3");
  // PINHOLE with 3 parameters: the reader runs off the end.
  ExpectDataError([&] { cams(CameraBytes(1, 3)); }, "truncated");
  // SIMPLE_PINHOLE followed by a spare parameter: trailing garbage.
  ExpectDataError([&] { cams(CameraBytes(0, 4)); }, "unexpected data");
  // A huge count is rejected before anything is allocated.
  ExpectDataError([&] { cams(CameraBytes(1, 4, uint64_t(1) << 60)); }, "corrupt or truncated");

  // Every truncation of a real images.bin / points3D.bin stream is detected.
  const SparseModel model = MakeModel();
  std::stringstream images, points;
  WriteImagesBinary(images, model.images);
  WritePoints3DBinary(points, model.points3D);
  const std::string image_bytes = images.str(), point_bytes = points.str();
  for (size_t cut = 0; cut < image_bytes.size(); cut += 7) {
    std::istringstream in(image_bytes.substr(0, cut));
    EXPECT_THROW(ReadImagesBinary(in, "images.bin"), DataError) << cut;
  }
  for (size_t cut = 0; cut < point_bytes.size(); cut += 5) {
    std::istringstream in(point_bytes.substr(0, cut));
    EXPECT_THROW(ReadPoints3DBinary(in, "points3D.bin"), DataError) << cut;
  }
  // A corrupt track length in the middle of the file.
  std::string corrupt = point_bytes;
  const size_t track_len_offset = 8 + 8 + 24 + 3 + 8;
  const uint64_t huge = uint64_t(1) << 40;
  std::memcpy(&corrupt[track_len_offset], &huge, 8);
  std::istringstream in(corrupt);
  ExpectDataError([&] { ReadPoints3DBinary(in, "points3D.bin"); }, "track length");
  ExpectDataError([&] { ReadCamerasBinary("/nonexistent/cameras.bin"); }, "/nonexistent/cameras.bin");
}

TEST(SparseModelIo, BadTextInput) {
  auto cams = [](const std::string& text) {
    std::istringstream in(text);
    return ReadCamerasText(in, "cameras.txt");
  };
  EXPECT_EQ(cams("# comment\n\n1 PINHOLE 100 80 50 50 40 40\n").size(), 1u);
  ExpectDataError([&] { cams("1 PINHOLE 100 80 50 50 40\n"); }, "3 parameters, expected 4");
  ExpectDataError([&] { cams("1 PINHOLE 100 80 50 50 40 40 1\n"); }, "5 parameters, expected 4");
  ExpectDataError([&] { cams("1 EQUIRECTANGULAR 100 80 1 2\n"); }, "unknown camera model 'EQUIRECTANGULAR'");
  ExpectDataError([&] { cams("hello world\n"); }, "line 1");
  ExpectDataError([&] { cams("1 PINHOLE 100 80 50 50 40 nan\n"); }, "non-finite");
  ExpectDataError([&] { cams("1 PINHOLE 0 80 50 50 40 40\n"); }, "positive");
  ExpectDataError([&] { cams("1 PINHOLE 100 80 50 50 40 40\n1 PINHOLE 100 80 50 50 40 40\n"); }, "duplicate");

  auto images = [](const std::string& text) {
    std::istringstream in(text);
    return ReadImagesText(in, "images.txt");
  };
  EXPECT_EQ(images("1 1 0 0 0 0 0 0 1 a.jpg\n\n").size(), 1u);
  ExpectDataError([&] { images("1 1 0 0 0 0 0 0 1\n\n"); }, "at least 10");
  ExpectDataError([&] { images("1 1 0 0 0 0 0 0 1 a.jpg\n1.0 2.0\n"); }, "triples");
  ExpectDataError([&] { images("1 1 0 0 0 0 0 0 1 a.jpg\n1.0 2.0 x\n"); }, "POINT3D_ID");
  ExpectDataError([&] { images("1 0 0 0 0 0 0 0 1 a.jpg\n\n"); }, "zero quaternion");

  auto points = [](const std::string& text) {
    std::istringstream in(text);
    return ReadPoints3DText(in, "points3D.txt");
  };
  EXPECT_EQ(points("5 1 2 3 10 20 30 0.5 1 0 2 0\n").size(), 1u);
  ExpectDataError([&] { points("5 1 2 3 10 20 300 0.5\n"); }, "colour 300");
  ExpectDataError([&] { points("5 1 2 3 10 20 30 0.5 1\n"); }, "odd number");
  ExpectDataError([&] { points("5 1 2 3 10 20\n"); }, "at least 8");
}

TEST(SparseModelIo, ValidateCatchesInconsistencies) {
  SparseModel model = MakeModel();
  model.images.at(2).camera_id = 42;
  ExpectDataError([&] { model.Validate("m"); }, "missing camera 42");

  model = MakeModel();
  model.points3D.at(100).track.push_back({77, 0});
  ExpectDataError([&] { model.Validate("m"); }, "missing image 77");

  model = MakeModel();
  model.points3D.at(100).track.push_back({2, 3});
  ExpectDataError([&] { model.Validate("m"); }, "2-D point 3");

  model = MakeModel();
  model.cameras.at(1).params.push_back(1.0);
  ExpectDataError([&] { model.Validate("m"); }, "5 parameters, expected 4");

  // Read from disk: an image naming a missing camera fails with the folder in the message.
  model = MakeModel();
  model.images.at(3).camera_id = 5;
  const std::string dir = testing::CreateTestDir("colmap_invalid");
  WriteSparseModelBinary(dir, model);
  ExpectDataError([&] { ReadSparseModel(dir); }, "missing camera 5");
}

}  // namespace
}  // namespace igev::io
