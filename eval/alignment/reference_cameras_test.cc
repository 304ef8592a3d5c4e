#include "eval/alignment/reference_cameras.h"

#include <gtest/gtest.h>

#include <fstream>
#include <sstream>

#include "io/base/check.h"
#include "io/base/file_util.h"
#include "tests/testing.h"

namespace igev::align {
namespace {

// Two records in the Middlebury layout; the second camera is rotated 90 degrees about z.
const char kPar[] =
    "2\n"
    "a0001.png 1520.4 0 302.32 0 1525.9 246.87 0 0 1  1 0 0 0 1 0 0 0 1  0.1 0.2 0.5\n"
    "a0002.png 1520.4 0 302.32 0 1525.9 246.87 0 0 1  0 -1 0 1 0 0 0 0 1  -0.1 0 0.5\n";

template <typename F>
std::string ErrorOf(F&& f) {
  try {
    f();
  } catch (const DataError& e) {
    return e.what();
  }
  return "";
}

TEST(MiddleburyPar, ReadsRecords) {
  std::istringstream in(kPar);
  const auto cameras = ReadMiddleburyPar(in, "test_par.txt");
  ASSERT_EQ(cameras.size(), 2u);
  EXPECT_EQ(cameras[0].name, "a0001.png");
  EXPECT_DOUBLE_EQ(cameras[0].K(0, 0), 1520.4);
  EXPECT_DOUBLE_EQ(cameras[0].K(1, 2), 246.87);
  EXPECT_LT((cameras[0].Center() - Eigen::Vector3d(-0.1, -0.2, -0.5)).norm(), 1e-12);
  EXPECT_DOUBLE_EQ(cameras[1].R(0, 1), -1);
  // c = -R^T t with R^T = [0 1 0; -1 0 0; 0 0 1], t = (-0.1, 0, 0.5).
  EXPECT_LT((cameras[1].Center() - Eigen::Vector3d(0, -0.1, -0.5)).norm(), 1e-12);
}

TEST(MiddleburyPar, RejectsBadInput) {
  auto read = [](const std::string& text) {
    return ErrorOf([&] {
      std::istringstream in(text);
      ReadMiddleburyPar(in, "bad_par.txt");
    });
  };
  EXPECT_NE(read("").find("bad_par.txt: empty"), std::string::npos);
  EXPECT_NE(read("two\n").find("number of images"), std::string::npos);
  EXPECT_NE(read("0\n").find("number of images is 0"), std::string::npos);
  // Announces 3, has 2.
  EXPECT_NE(read(std::string("3") + (kPar + 1)).find("ends after 2"), std::string::npos);
  // Truncated record.
  EXPECT_NE(read("1\nx.png 1 0 0 0 1 0 0 0 1 1 0 0 0 1 0 0 0 1 0 0\n").find("end of file"), std::string::npos);
  // Non-numeric value.
  EXPECT_NE(read("1\nx.png 1 0 0 0 1 0 0 0 1 1 0 0 0 1 0 0 0 1 0 0 abc\n").find("'abc'"), std::string::npos);
  // Not a rotation (scaled).
  EXPECT_NE(read("1\nx.png 1 0 0 0 1 0 0 0 1 2 0 0 0 2 0 0 0 2 0 0 1\n").find("not a rotation"), std::string::npos);
  // Bad K (zero focal length).
  EXPECT_NE(read("1\nx.png 0 0 0 0 1 0 0 0 1 1 0 0 0 1 0 0 0 1 0 0 1\n").find("intrinsic"), std::string::npos);
  // Extra data and duplicates.
  EXPECT_NE(read(std::string("1") + (kPar + 1)).find("unexpected data"), std::string::npos);
  const std::string dup = "2\nx.png 1 0 0 0 1 0 0 0 1 1 0 0 0 1 0 0 0 1 0 0 1\n"
                          "x.png 1 0 0 0 1 0 0 0 1 1 0 0 0 1 0 0 0 1 0 0 1\n";
  EXPECT_NE(read(dup).find("duplicate"), std::string::npos);
  EXPECT_THROW(ReadMiddleburyPar("/nonexistent/x_par.txt"), DataError);
}

TEST(MiddleburyPar, ReadsTempleRing) {
  IGEV_SHARED_OR_SKIP(par, "data/middlebury-mvs-templeRing/templeR_par.txt");
  const auto cameras = ReadMiddleburyPar(par);
  ASSERT_EQ(cameras.size(), 47u);
  EXPECT_EQ(cameras.front().name, "templeR0001.png");
  EXPECT_EQ(cameras.back().name, "templeR0047.png");
  // P = K [R | t] from the file, checked against the first record's numbers.
  EXPECT_DOUBLE_EQ(cameras[0].K(0, 0), 1520.4);
  EXPECT_NEAR(cameras[0].t.z(), 0.52269561933, 1e-12);
  // The cameras form a ring around the temple: all centres at a similar distance from the centroid.
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  for (const auto& c : cameras) centroid += c.Center();
  centroid /= cameras.size();
  double min_r = 1e9, max_r = 0;
  for (const auto& c : cameras) {
    min_r = std::min(min_r, (c.Center() - centroid).norm());
    max_r = std::max(max_r, (c.Center() - centroid).norm());
  }
  EXPECT_GT(min_r, 0.8 * max_r);
}

const char kStrecha[] =
    "2759.48 0 1520.69\n0 2764.16 1006.81\n0 0 1\n"
    "0 0 0\n"
    "0.450927 -0.0945642 -0.887537\n-0.892535 -0.0401974 -0.449183\n0.00679989 0.994707 -0.102528\n"
    "-7.28137 -7.57667 0.204446\n"
    "3072 2048\n";

TEST(StrechaCamera, ReadsCameraToWorldAndCentre) {
  std::istringstream in(kStrecha);
  const ReferenceCamera camera = ReadStrechaCamera(in, "0000.png.camera", "0000.png");
  EXPECT_EQ(camera.name, "0000.png");
  EXPECT_EQ(camera.width, 3072);
  EXPECT_EQ(camera.height, 2048);
  EXPECT_DOUBLE_EQ(camera.K(0, 2), 1520.69);
  EXPECT_LT((camera.Center() - Eigen::Vector3d(-7.28137, -7.57667, 0.204446)).norm(), 1e-9);
  // The file's R is camera-to-world: its first column is the camera x axis in world coordinates,
  // i.e. the first row of the world-to-camera rotation.
  EXPECT_NEAR(camera.R(0, 0), 0.450927, 1e-5);
  EXPECT_NEAR(camera.R(0, 1), -0.892535, 1e-5);
  EXPECT_NEAR(camera.R(1, 0), -0.0945642, 1e-5);
}

TEST(StrechaCamera, RejectsBadInputAndReadsFolders) {
  auto read = [](const std::string& text) {
    return ErrorOf([&] {
      std::istringstream in(text);
      ReadStrechaCamera(in, "bad.camera", "bad");
    });
  };
  const std::string good = kStrecha;
  EXPECT_NE(read(good.substr(0, good.size() - 6)).find("end of file"), std::string::npos);
  std::string bad_size = good;
  bad_size.replace(bad_size.find("3072 2048"), 9, "3072 -20");
  EXPECT_NE(read(bad_size).find("bad image size"), std::string::npos);
  std::string bad_r = good;
  bad_r.replace(bad_r.find("0.450927"), 8, "1.450927");
  EXPECT_NE(read(bad_r).find("not a rotation"), std::string::npos);
  EXPECT_NE(read(good + "7\n").find("unexpected data"), std::string::npos);

  const std::string dir = testing::CreateTestDir("strecha");
  EXPECT_THROW(ReadStrechaCameraDir(dir), DataError);
  for (const char* name : {"0001.png.camera", "0000.png.camera"}) {
    std::ofstream(JoinPath(dir, name)) << kStrecha;
  }
  EXPECT_EQ(DetectReferenceFormat(dir), ReferenceFormat::kStrecha);
  const auto cameras = ReadReferenceCameras(dir);
  ASSERT_EQ(cameras.size(), 2u);
  EXPECT_EQ(cameras[0].name, "0000.png");
  EXPECT_EQ(cameras[1].name, "0001.png");
}

TEST(MvsnetCameras, ReadsCamsFolder) {
  const std::string scan = testing::CreateTestDir("mvsnet");
  CreateDirs(JoinPath(scan, "cams"));
  for (int i : {0, 7}) {
    char name[64];
    std::snprintf(name, sizeof(name), "cams/%08d_cam.txt", i);
    std::ofstream(JoinPath(scan, name)) << "extrinsic\n0 -1 0 " << i << "\n1 0 0 2\n0 0 1 3\n0 0 0 1\n\n"
                                        << "intrinsic\n361.5 0 82.9\n0 361.5 66.4\n0 0 1\n\n425 2.5\n";
  }
  EXPECT_EQ(DetectReferenceFormat(scan), ReferenceFormat::kMvsnet);
  const auto cameras = ReadReferenceCameras(scan);
  ASSERT_EQ(cameras.size(), 2u);
  EXPECT_EQ(cameras[1].name, "00000007_cam.txt");
  EXPECT_EQ(MatchKey(cameras[1].name), "7");
  EXPECT_DOUBLE_EQ(cameras[1].K(0, 0), 361.5);
  // c = -R^T t with R^T = [0 1 0; -1 0 0; 0 0 1], t = (7, 2, 3).
  EXPECT_LT((cameras[1].Center() - Eigen::Vector3d(-2, 7, -3)).norm(), 1e-12);
}

TEST(ReferenceFormat, DetectsAndRejects) {
  const std::string dir = testing::CreateTestDir("detect");
  EXPECT_THROW(DetectReferenceFormat(JoinPath(dir, "missing")), DataError);
  EXPECT_THROW(DetectReferenceFormat(dir), DataError);  // empty folder
  std::ofstream(JoinPath(dir, "scene_par.txt")) << kPar;
  EXPECT_EQ(DetectReferenceFormat(JoinPath(dir, "scene_par.txt")), ReferenceFormat::kMiddleburyPar);
  EXPECT_EQ(DetectReferenceFormat(dir), ReferenceFormat::kMiddleburyPar);
  EXPECT_EQ(ReadReferenceCameras(dir).size(), 2u);
  EXPECT_EQ(ReferenceFormatFromName("strecha"), ReferenceFormat::kStrecha);
  EXPECT_THROW(ReferenceFormatFromName("bundler"), Error);
}

TEST(MatchKey, StemsAndDtuNumbering) {
  EXPECT_EQ(MatchKey("templeR0001.png"), "templeR0001");
  EXPECT_EQ(MatchKey("images/templeR0001.png"), MatchKey("templeR0001.png"));
  EXPECT_EQ(MatchKey("0000.png.camera"), MatchKey("0000.jpg"));
  // DTU: rect_NNN is 1-based, MVSNet's %08d 0-based.
  EXPECT_EQ(MatchKey("rect_001_3_r5000.png"), "0");
  EXPECT_EQ(MatchKey("rect_013_max.png"), "12");
  EXPECT_EQ(MatchKey("00000012.jpg"), "12");
  EXPECT_EQ(MatchKey("00000012_cam.txt"), "12");
  EXPECT_EQ(MatchKey("rect_100_0_r5000.png"), "99");
  EXPECT_EQ(MatchKey("00000000.jpg"), "0");
  EXPECT_NE(MatchKey("DSC_0012.JPG"), MatchKey("00000012.jpg"));
  EXPECT_EQ(MatchKey("DSC_0012.JPG"), "DSC_0012");
}

}  // namespace
}  // namespace igev::align
