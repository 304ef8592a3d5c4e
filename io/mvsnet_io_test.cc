#include "io/mvsnet_io.h"

#include <gtest/gtest.h>

#include <sstream>

#include "io/base/check.h"
#include "io/base/file_util.h"
#include "tests/testing.h"

namespace igev::io {
namespace {

const char* kGoodCam =
    "extrinsic\n"
    "0.997564050 0.000000000 -0.069756474 41.853884246\n"
    "-0.015850737 0.973841210 -0.226676096 116.528833215\n"
    "0.067931729 0.227229616 0.971468981 28.690890818\n"
    "0.000000000 0.000000000 0.000000000 1.000000000\n"
    "\n"
    "intrinsic\n"
    "150.000000000 0.000000000 80.000000000\n"
    "0.000000000 150.000000000 64.000000000\n"
    "0.000000000 0.000000000 1.000000000\n"
    "\n"
    "425 2.5 192 935\n";

MvsnetCamera ParseCam(const std::string& text) {
  std::istringstream in(text);
  return ReadMvsnetCamera(in, "test_cam.txt");
}

std::vector<ViewPair> ParsePair(const std::string& text) {
  std::istringstream in(text);
  return ReadPairFile(in, "test_pair.txt");
}

// Replaces the first occurrence of `from` in `text`.
std::string Replace(std::string text, const std::string& from, const std::string& to) {
  const size_t pos = text.find(from);
  EXPECT_NE(pos, std::string::npos) << from;
  return text.replace(pos, from.size(), to);
}

using igev::testing::ExpectDataError;

TEST(MvsnetCamera, ParsesAllBlocks) {
  const MvsnetCamera cam = ParseCam(kGoodCam);
  EXPECT_DOUBLE_EQ(cam.extrinsic(0, 0), 0.997564050);
  EXPECT_DOUBLE_EQ(cam.extrinsic(1, 3), 116.528833215);
  EXPECT_DOUBLE_EQ(cam.extrinsic(3, 3), 1.0);
  EXPECT_DOUBLE_EQ(cam.intrinsic(0, 0), 150.0);
  EXPECT_DOUBLE_EQ(cam.intrinsic(1, 2), 64.0);
  ASSERT_EQ(cam.depth_tokens.size(), 4u);
  EXPECT_DOUBLE_EQ(cam.depth_min(), 425.0);
  EXPECT_DOUBLE_EQ(cam.depth_max(), 935.0);  // IGEV: last token
}

TEST(MvsnetCamera, TwoTokenDepthLineKeepsIgevRule) {
  const MvsnetCamera cam = ParseCam(Replace(kGoodCam, "425 2.5 192 935", "425 2.5"));
  EXPECT_DOUBLE_EQ(cam.depth_min(), 425.0);
  EXPECT_DOUBLE_EQ(cam.depth_max(), 2.5);
}

TEST(MvsnetCamera, RoundTripIsExact) {
  MvsnetCamera cam = ParseCam(kGoodCam);
  cam.extrinsic(0, 3) = 1.0 / 3.0;
  cam.depth_tokens = {0.1234567890123, 7.25};
  std::stringstream buffer;
  WriteMvsnetCamera(buffer, cam);
  const MvsnetCamera back = ReadMvsnetCamera(buffer, "buffer");
  EXPECT_EQ(back.extrinsic, cam.extrinsic);
  EXPECT_EQ(back.intrinsic, cam.intrinsic);
  EXPECT_EQ(back.depth_tokens, cam.depth_tokens);

  const std::string dir = testing::CreateTestDir("mvsnet_cam");
  const std::string path = JoinPath(dir, "00000000_cam.txt");
  WriteMvsnetCamera(path, cam);
  EXPECT_EQ(ReadMvsnetCamera(path).extrinsic, cam.extrinsic);
}

TEST(MvsnetCamera, WriterRejectsMissingDepthLine) {
  MvsnetCamera cam;
  std::stringstream buffer;
  EXPECT_THROW(WriteMvsnetCamera(buffer, cam), Error);
}

TEST(MvsnetCamera, BadInput) {
  ExpectDataError([] { ParseCam(Replace(kGoodCam, "intrinsic", "intrinsics")); }, "expected 'intrinsic'");
  // Intrinsic block missing entirely.
  ExpectDataError([] { ParseCam(std::string(kGoodCam).substr(0, std::string(kGoodCam).find("intrinsic"))); },
                  "missing 'intrinsic'");
  ExpectDataError([] { ParseCam(Replace(kGoodCam, "150.000000000 0.000000000 80", "nan 0.000000000 80")); },
                  "non-finite");
  ExpectDataError([] { ParseCam(Replace(kGoodCam, "425 2.5 192 935", "425 inf")); }, "non-finite");
  ExpectDataError([] { ParseCam(Replace(kGoodCam, "41.853884246", "41.85x")); }, "expected a number");
  ExpectDataError([] { ParseCam(Replace(kGoodCam, "\n425 2.5 192 935\n", "\n")); }, "depth line");
  ExpectDataError([] { ParseCam(Replace(kGoodCam, "0.997564050 0.000000000", "2.0 0.000000000")); },
                  "not a rotation");
  ExpectDataError([] { ParseCam(Replace(kGoodCam, "150.000000000 0.000000000 80", "-150 0 80")); },
                  "focal");
  ExpectDataError([] { ParseCam(std::string(kGoodCam) + "extra stuff\n"); }, "unexpected content");
  ExpectDataError([] { ParseCam(""); }, "truncated");
  ExpectDataError([] { ReadMvsnetCamera("/nonexistent/00000000_cam.txt"); }, "/nonexistent/00000000_cam.txt");
}

TEST(PairFile, ParsesAndRoundTrips) {
  const std::vector<ViewPair> pairs = ParsePair("3\n0\n2 1 50.5 2 10\n1\n1 0 50.5\n2\n0\n");
  ASSERT_EQ(pairs.size(), 3u);
  EXPECT_EQ(pairs[0].ref_id, 0);
  ASSERT_EQ(pairs[0].sources.size(), 2u);
  EXPECT_EQ(pairs[0].sources[1].first, 2);
  EXPECT_DOUBLE_EQ(pairs[0].sources[0].second, 50.5);
  EXPECT_TRUE(pairs[2].sources.empty());

  std::stringstream buffer;
  WritePairFile(buffer, pairs);
  const std::vector<ViewPair> back = ReadPairFile(buffer, "buffer");
  ASSERT_EQ(back.size(), pairs.size());
  for (size_t i = 0; i < pairs.size(); ++i) {
    EXPECT_EQ(back[i].ref_id, pairs[i].ref_id);
    EXPECT_EQ(back[i].sources, pairs[i].sources);
  }
}

TEST(PairFile, BadInput) {
  ExpectDataError([] { ParsePair("3\n0\n1 1 5\n1\n1 0 5\n"); }, "truncated");       // 2 of 3 views
  ExpectDataError([] { ParsePair("1\n0\n0\n1\n0\n"); }, "count mismatch");          // extra view
  ExpectDataError([] { ParsePair("2\n0\n1 -1 1.0\n1\n1 0 1\n"); }, "out of range");
  ExpectDataError([] { ParsePair("2\n-4\n1 1 1.0\n1\n1 0 1\n"); }, "out of range");
  // Ids index the scan's views: a subset file is structurally fine, CheckPairIds bounds the ids.
  const std::vector<ViewPair> subset = ParsePair("2\n0\n1 5 1.0\n5\n1 0 1\n");
  EXPECT_NO_THROW(CheckPairIds(subset, 6, "subset"));
  ExpectDataError([&] { CheckPairIds(subset, 5, "subset"); }, "source view id 5 of view 0 out of range");
  ExpectDataError([&] { CheckPairIds(ParsePair("1\n3\n0\n"), 3, "p"); }, "reference view id 3");
  ExpectDataError([] { ParsePair("2\n0\n1 1 nan\n1\n1 0 1\n"); }, "non-finite");
  ExpectDataError([] { ParsePair("2\n0\n1 0 1.0\n1\n1 0 1\n"); }, "itself");
  ExpectDataError([] { ParsePair("2\n0\n1 1 1.0\n0\n1 1 1\n"); }, "twice");
  ExpectDataError([] { ParsePair("2\n0\n5 1 1.0\n1\n0\n"); }, "declares 5 source views");
  ExpectDataError([] { ParsePair("two\n"); }, "expected an integer");
  ExpectDataError([] { ParsePair(""); }, "empty");
  ExpectDataError([] { ParsePair("1000000000\n0\n0\n"); }, "truncated");  // no huge reservation
}

TEST(MvsnetLayout, ReadsFixtureScan) {
  IGEV_SHARED_OR_SKIP(scan, "fixtures/fusion_dtu_layout/scan");
  const std::vector<ViewPair> pairs = ReadPairFile(JoinPath(scan, "pair.txt"));
  ASSERT_EQ(pairs.size(), 8u);
  CheckPairIds(pairs, 8, "pair.txt");
  EXPECT_EQ(pairs[3].ref_id, 3);
  ASSERT_EQ(pairs[3].sources.size(), 4u);
  EXPECT_EQ(pairs[3].sources[0].first, 2);
  EXPECT_DOUBLE_EQ(pairs[3].sources[0].second, 50.0);
  EXPECT_DOUBLE_EQ(pairs[3].sources[3].second, 33.333);

  for (int view = 0; view < 8; ++view) {
    const std::string cam_path = FindMvsnetCameraPath(scan, view);
    EXPECT_NE(cam_path.find("cams_1"), std::string::npos);
    const MvsnetCamera cam = ReadMvsnetCamera(cam_path);
    EXPECT_DOUBLE_EQ(cam.intrinsic(0, 0), 150.0);
    EXPECT_DOUBLE_EQ(cam.depth_min(), 425.0);
    EXPECT_DOUBLE_EQ(cam.depth_max(), 935.0);
    const Eigen::Matrix3d R = cam.extrinsic.topLeftCorner<3, 3>();
    EXPECT_LT((R * R.transpose() - Eigen::Matrix3d::Identity()).norm(), 1e-6);
    EXPECT_TRUE(FileExists(FindMvsnetImagePath(scan, view)));
  }
  const MvsnetCamera cam3 = ReadMvsnetCamera(FindMvsnetCameraPath(scan, 3));
  EXPECT_DOUBLE_EQ(cam3.extrinsic(2, 3), 28.690890818);
  ExpectDataError([&] { FindMvsnetCameraPath(scan, 99); }, "00000099_cam.txt");
  ExpectDataError([&] { FindMvsnetImagePath(scan, 99); }, "view 99");
}

}  // namespace
}  // namespace igev::io
