// The stereo controller and the igev_stereo command's library: input validation with errors that
// name the file, pair discovery, calibration, the output encodings, and the demo path against the
// IGEV-Stereo fixture (case_b through PNG files gives the authors' test_mode output).
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <torch/torch.h>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "io/base/check.h"
#include "io/base/file_util.h"
#include "io/depth_io.h"
#include "io/image_io.h"
#include "io/point_cloud.h"
#include "stereo/core/state_dict.h"
#include "stereo/stereo_calib.h"
#include "stereo/stereo_matcher.h"
#include "stereo/stereo_runner.h"
#include "tests/testing.h"

namespace igev::stereo {
namespace {
namespace fs = std::filesystem;

cv::Mat RandomRgb(int rows, int cols, int seed) {
  cv::Mat m(rows, cols, CV_8UC3);
  cv::RNG rng(seed);
  rng.fill(m, cv::RNG::UNIFORM, 0, 256);
  return m;
}

std::string WritePng(const std::string& dir, const std::string& name, const cv::Mat& image) {
  const std::string path = JoinPath(dir, name);
  fs::create_directories(fs::path(path).parent_path());
  EXPECT_TRUE(cv::imwrite(path, image));
  return path;
}

using igev::testing::ExpectDataError;

size_t CountFiles(const std::string& dir) {
  if (!fs::exists(dir)) return 0;
  return static_cast<size_t>(std::distance(fs::directory_iterator(dir), fs::directory_iterator()));
}

TEST(ReadStereoPair, ValidatesTheInputs) {
  const std::string dir = testing::CreateTestDir("stereo_pair");
  const std::string a = WritePng(dir, "a.png", RandomRgb(20, 30, 1));
  const std::string b = WritePng(dir, "b.png", RandomRgb(20, 30, 2));
  const std::string small = WritePng(dir, "small.png", RandomRgb(20, 28, 3));
  cv::Mat gray(20, 30, CV_8UC1, cv::Scalar(77));
  const std::string g = WritePng(dir, "g.png", gray);
  const std::string g2 = WritePng(dir, "g2.png", gray);
  const std::string deep = WritePng(dir, "deep.png", cv::Mat(20, 30, CV_16UC1, cv::Scalar(1000)));
  {
    std::ofstream junk(JoinPath(dir, "junk.png"));
    junk << "not an image";
  }
  const StereoPairImages ok = ReadStereoPair(a, b);
  EXPECT_EQ(ok.left_rgb.type(), CV_8UC3);
  EXPECT_FALSE(ok.grayscale);
  // RGB order (OpenCV decodes BGR).
  const cv::Mat bgr = cv::imread(a);
  EXPECT_EQ(ok.left_rgb.at<cv::Vec3b>(3, 4)[0], bgr.at<cv::Vec3b>(3, 4)[2]);
  const StereoPairImages grays = ReadStereoPair(g, g2);
  EXPECT_TRUE(grays.grayscale);
  EXPECT_EQ(grays.left_rgb.at<cv::Vec3b>(0, 0), cv::Vec3b(77, 77, 77));

  ExpectDataError([&] { ReadStereoPair(JoinPath(dir, "missing.png"), b); }, "missing.png");
  ExpectDataError([&] { ReadStereoPair(a, small); }, "small.png");
  ExpectDataError([&] { ReadStereoPair(g, b); }, "g.png");
  ExpectDataError([&] { ReadStereoPair(a, g); }, "grayscale");
  ExpectDataError([&] { ReadStereoPair(a, deep); }, "deep.png");
  ExpectDataError([&] { ReadStereoPair(JoinPath(dir, "junk.png"), b); }, "junk.png");
  ExpectDataError([&] { ReadStereoPair(dir, b); }, "directory");
}

TEST(FindStereoPairs, FilesFoldersAndPatterns) {
  const std::string dir = testing::CreateTestDir("stereo_find");
  const cv::Mat img = RandomRgb(8, 8, 4);
  for (const std::string n : {"000000_10.png", "000001_10.png"}) {
    WritePng(dir, "image_2/" + n, img);
    WritePng(dir, "image_3/" + n, img);
  }
  {
    std::ofstream notes(JoinPath(dir, "image_2/notes.txt"));  // not an image: ignored
    notes << "calibration notes";
  }
  auto pairs = FindStereoPairs(JoinPath(dir, "image_2"), JoinPath(dir, "image_3"));
  ASSERT_EQ(pairs.size(), 2u);
  EXPECT_EQ(pairs[0].name, "000000_10");
  EXPECT_EQ(fs::path(pairs[1].right).filename(), "000001_10.png");
  EXPECT_NE(pairs[1].right.find("image_3"), std::string::npos);

  for (const std::string scene : {"Adirondack", "Teddy"}) {
    WritePng(dir, "mb/" + scene + "/im0.png", img);
    WritePng(dir, "mb/" + scene + "/im1.png", img);
  }
  pairs = FindStereoPairs(JoinPath(dir, "mb/*/im0.png"), JoinPath(dir, "mb/*/im1.png"));
  ASSERT_EQ(pairs.size(), 2u);
  EXPECT_EQ(pairs[0].name, "Adirondack_im0");
  EXPECT_EQ(pairs[1].name, "Teddy_im0");
  EXPECT_NE(pairs[1].right.find("Teddy/im1.png"), std::string::npos);

  pairs = FindStereoPairs(JoinPath(dir, "mb/Teddy/im0.png"), JoinPath(dir, "mb/Teddy/im1.png"));
  ASSERT_EQ(pairs.size(), 1u);
  EXPECT_EQ(pairs[0].name, "im0");

  WritePng(dir, "image_2/000002_10.png", img);
  ExpectDataError([&] { FindStereoPairs(JoinPath(dir, "image_2"), JoinPath(dir, "image_3")); }, "000002_10.png");
  ExpectDataError([&] { FindStereoPairs(JoinPath(dir, "mb/*/im0.png"), JoinPath(dir, "mb/T*/im1.png")); }, "matches 1");
  ExpectDataError([&] { FindStereoPairs(JoinPath(dir, "nothing*.png"), JoinPath(dir, "mb/*/im1.png")); }, "nothing");
  ExpectDataError([&] { FindStereoPairs(JoinPath(dir, "image_2"), JoinPath(dir, "mb/Teddy/im1.png")); }, "not a folder");
}

TEST(StereoCalib, ReadsMiddleburyAndConvertsDisparity) {
  std::istringstream in(
      "cam0=[1038.018 0 322.037; 0 1038.018 243.393; 0 0 1]\ncam1=[1038.018 0 375.308; 0 1038.018 243.393; 0 0 1]\n"
      "doffs=53.271\nbaseline=176.252\nwidth=718\nheight=496\nndisp=73\n");
  const StereoCalibration c = ReadStereoCalibration(in, "calib.txt");
  EXPECT_DOUBLE_EQ(c.fx, 1038.018);
  EXPECT_DOUBLE_EQ(c.cx, 322.037);
  EXPECT_DOUBLE_EQ(c.cy, 243.393);
  EXPECT_DOUBLE_EQ(c.doffs, 53.271);
  EXPECT_DOUBLE_EQ(c.baseline, 176.252);
  EXPECT_EQ(c.width, 718);
  EXPECT_EQ(c.height, 496);
  cv::Mat disp(1, 3, CV_32FC1);
  disp.at<float>(0, 0) = 40.f;
  disp.at<float>(0, 1) = -60.f;  // d + doffs < 0: invalid
  disp.at<float>(0, 2) = std::nanf("");
  const cv::Mat depth = DisparityToDepth(disp, c);
  EXPECT_NEAR(depth.at<float>(0, 0), 176.252 * 1038.018 / (40 + 53.271), 1e-2);
  EXPECT_EQ(depth.at<float>(0, 1), 0.f);
  EXPECT_EQ(depth.at<float>(0, 2), 0.f);
  // Back-projection: pixel (0, 0) at depth Z lies at ((0 − cx)·Z/f, (0 − cy)·Z/f, Z).
  const io::PointCloud cloud = DepthToPointCloud(depth, cv::Mat(1, 3, CV_8UC3, cv::Scalar(1, 2, 3)), c);
  ASSERT_EQ(cloud.size(), 1u);
  const float z = depth.at<float>(0, 0);
  EXPECT_NEAR(cloud.points[0].x(), -322.037 * z / 1038.018, 1e-2);
  EXPECT_NEAR(cloud.points[0].y(), -243.393 * z / 1038.018, 1e-2);
  EXPECT_EQ(cloud.colors[0][2], 3);

  std::istringstream no_cam("baseline=1\n");
  ExpectDataError([&] { ReadStereoCalibration(no_cam, "bad_calib.txt"); }, "bad_calib.txt");
  std::istringstream bad_matrix("cam0=[1 0 2; 0 1]\nbaseline=1\n");
  ExpectDataError([&] { ReadStereoCalibration(bad_matrix, "bad_calib.txt"); }, "cam0");
  std::istringstream zero_baseline("cam0=[1 0 2; 0 1 3; 0 0 1]\nbaseline=0\n");
  ExpectDataError([&] { ReadStereoCalibration(zero_baseline, "bad_calib.txt"); }, "baseline");
  ExpectDataError([&] { ReadStereoCalibration("/nonexistent/calib.txt"); }, "/nonexistent/calib.txt");
}

TEST(StereoCalib, ReadsTheSharedMiddleburyFile) {
  IGEV_SHARED_OR_SKIP(path, "data/middlebury2014-Q/Adirondack/calib.txt");
  const StereoCalibration c = ReadStereoCalibration(path);
  EXPECT_DOUBLE_EQ(c.fx, 1038.018);
  EXPECT_EQ(c.width, 718);
}

TEST(EncodeDisparityPng16, IsKittiRoundedTimes256) {
  cv::Mat d(1, 5, CV_32FC1);
  d.at<float>(0, 0) = 1.5f;
  d.at<float>(0, 1) = 0.00195f;  // 0.4992 → 0
  d.at<float>(0, 2) = 0.002f;    // 0.512 → 1
  d.at<float>(0, 3) = -3.f;
  d.at<float>(0, 4) = 300.f;     // 76800 → clamped to 65535
  const cv::Mat e = EncodeDisparityPng16(d);
  ASSERT_EQ(e.type(), CV_16UC1);
  EXPECT_EQ(e.at<uint16_t>(0, 0), 384);
  EXPECT_EQ(e.at<uint16_t>(0, 1), 0);
  EXPECT_EQ(e.at<uint16_t>(0, 2), 1);
  EXPECT_EQ(e.at<uint16_t>(0, 3), 0);
  EXPECT_EQ(e.at<uint16_t>(0, 4), 65535);
}

TEST(StereoMatcher, RejectsMissingAndWrongWeights) {
  StereoMatcherOptions options;
  EXPECT_THROW(StereoMatcher{options}, Error) << "no weights";
  options.weights = "/nonexistent/igev_stereo.pth";
  ExpectDataError([&] { StereoMatcher m(options); }, "/nonexistent/igev_stereo.pth");
  IGEV_SHARED_OR_SKIP(mvs_weights, "fixtures/igev_mvs/weights.ckpt");
  options.weights = mvs_weights;
  ExpectDataError([&] { StereoMatcher m(options); }, "cnet.conv1.weight");
}

// The matcher on the fixture's own inputs (float RGB 0..255, handed over as CV_32FC3 in RGB order)
// gives the authors' test_mode output: the HWC→CHW conversion, channel order and the demo path
// (3 iterations, test mode) are those of the Python code. File decoding is covered above
// (RGB order) and by RunStereo below (files → the same numbers as Match).
TEST(StereoMatcher, MatchReproducesTheFixture) {
  IGEV_SHARED_OR_SKIP(weights, "fixtures/igev_stereo/weights.pth");
  IGEV_SHARED_OR_SKIP(case_b, "fixtures/igev_stereo/case_b.pt");
  const auto fx = core::LoadTensorFile(case_b);
  auto to_mat = [&](const std::string& key) {
    const torch::Tensor t = fx.at(key)[0].permute({1, 2, 0}).contiguous();  // (H,W,3) RGB 0..255
    return cv::Mat(static_cast<int>(t.size(0)), static_cast<int>(t.size(1)), CV_32FC3, t.data_ptr<float>()).clone();
  };
  StereoMatcherOptions options;
  options.weights = weights;
  options.iterations = 3;
  StereoMatcher matcher(options);
  const cv::Mat disp = matcher.Match(to_mat("left"), to_mat("right"));
  const torch::Tensor expected = fx.at("test_mode_out")[0][0].contiguous();
  ASSERT_EQ(disp.rows, expected.size(0));
  ASSERT_EQ(disp.cols, expected.size(1));
  const cv::Mat expected_mat(disp.rows, disp.cols, CV_32FC1, expected.data_ptr<float>());
  EXPECT_LE(cv::norm(disp, expected_mat, cv::NORM_INF), 1e-3);
  EXPECT_GT(matcher.last_seconds(), 0);
  // Swapping the channels (BGR) changes the result: the order matters and is RGB.
  cv::Mat bgr_left, bgr_right;
  cv::cvtColor(to_mat("left"), bgr_left, cv::COLOR_RGB2BGR);
  cv::cvtColor(to_mat("right"), bgr_right, cv::COLOR_RGB2BGR);
  EXPECT_GT(cv::norm(matcher.Match(bgr_left, bgr_right), expected_mat, cv::NORM_INF), 1e-2);
}

// input_scale resamples around the network and scales the volume range with the image, nothing
// else: the result equals an unscaled matcher with half the range (192 -> 96) on the resized pair,
// resized back and multiplied by the width ratio (here 96/48 = 2).
TEST(StereoMatcher, InputScaleResizesAroundTheNetwork) {
  IGEV_SHARED_OR_SKIP(weights, "fixtures/igev_stereo/weights.pth");
  const cv::Mat wide = RandomRgb(64, 102, 7);
  const cv::Mat left = wide(cv::Rect(6, 0, 96, 64)).clone(), right = wide(cv::Rect(0, 0, 96, 64)).clone();
  StereoMatcherOptions options;
  options.weights = weights;
  options.iterations = 2;
  StereoMatcher unscaled(options);
  options.max_disp = 96;
  StereoMatcher unscaled_half_range(options);
  options.max_disp = 192;
  options.input_scale = 0.5;
  StereoMatcher half(options);
  const cv::Mat scaled = half.Match(left, right);
  ASSERT_EQ(scaled.size(), left.size());
  // Resized as float (0..255), not through OpenCV's fixed-point 8-bit path: the authors' order.
  cv::Mat float_left, float_right, small_left, small_right, expected;
  left.convertTo(float_left, CV_32FC3);
  right.convertTo(float_right, CV_32FC3);
  cv::resize(float_left, small_left, cv::Size(48, 32), 0, 0, cv::INTER_LINEAR);
  cv::resize(float_right, small_right, cv::Size(48, 32), 0, 0, cv::INTER_LINEAR);
  cv::resize(unscaled_half_range.Match(small_left, small_right), expected, left.size(), 0, 0, cv::INTER_LINEAR);
  expected *= 2.0;
  EXPECT_LE(cv::norm(scaled, expected, cv::NORM_INF), 1e-4);
  EXPECT_GT(cv::norm(scaled, unscaled.Match(left, right), cv::NORM_INF), 1e-2) << "the scale must change something";
  for (double bad : {0.0, -1.0, 4.5}) {
    options.input_scale = bad;
    EXPECT_THROW(StereoMatcher{options}, Error) << bad;
  }
}

TEST(RunStereo, WritesEveryOutputAndNothingOnBadInput) {
  IGEV_SHARED_OR_SKIP(weights, "fixtures/igev_stereo/weights.pth");
  const std::string dir = testing::CreateTestDir("run_stereo");
  // A textured left image and a right image shifted by 6 pixels, 50×70 (padded to 64×96 inside).
  const cv::Mat left = RandomRgb(50, 76, 5);
  const std::string l = WritePng(dir, "in/left.png", left(cv::Rect(6, 0, 70, 50)).clone());
  const std::string r = WritePng(dir, "in/right.png", left(cv::Rect(0, 0, 70, 50)).clone());
  StereoRunOptions options;
  options.left = l;
  options.right = r;
  options.output_dir = JoinPath(dir, "out");
  options.matcher.weights = weights;
  options.matcher.iterations = 2;
  options.focal = 100;
  options.baseline = 0.5;
  const auto results = RunStereo(options);
  ASSERT_EQ(results.size(), 1u);
  EXPECT_EQ(results[0].name, "left");
  EXPECT_EQ(results[0].outputs.size(), 5u);
  EXPECT_EQ(CountFiles(options.output_dir), 5u) << "no temporary files left";
  const cv::Mat disp = io::ReadPfm(JoinPath(options.output_dir, "left_disp.pfm"));
  ASSERT_EQ(disp.size(), cv::Size(70, 50));
  // The same numbers as the matcher on the same files.
  StereoMatcher matcher(options.matcher);
  const cv::Mat direct = matcher.MatchFiles(l, r);
  EXPECT_LE(cv::norm(direct, disp, cv::NORM_INF), 1e-4);
  const cv::Mat png16 = cv::imread(JoinPath(options.output_dir, "left_disp.png"), cv::IMREAD_UNCHANGED);
  ASSERT_EQ(png16.type(), CV_16UC1);
  EXPECT_EQ(cv::norm(png16, EncodeDisparityPng16(disp), cv::NORM_INF), 0);
  const cv::Mat color = cv::imread(JoinPath(options.output_dir, "left_disp_color.png"));
  EXPECT_EQ(color.size(), cv::Size(70, 50));
  const cv::Mat depth = io::ReadPfm(JoinPath(options.output_dir, "left_depth.pfm"));
  int positive = 0;
  for (int y = 0; y < disp.rows; ++y) {
    for (int x = 0; x < disp.cols; ++x) {
      const float d = disp.at<float>(y, x);
      if (d > 0) {
        ++positive;
        EXPECT_NEAR(depth.at<float>(y, x), 50.0 / d, 1e-3 * 50.0 / d);
      } else {
        EXPECT_EQ(depth.at<float>(y, x), 0.f);
      }
    }
  }
  const io::PointCloud cloud = io::ReadPointCloudPly(JoinPath(options.output_dir, "left_cloud.ply"));
  EXPECT_EQ(static_cast<int>(cloud.size()), positive);
  EXPECT_TRUE(cloud.HasColors());

  // Bad inputs: an error naming the file, and no output folder at all.
  StereoRunOptions bad = options;
  bad.output_dir = JoinPath(dir, "bad_out");
  bad.right = WritePng(dir, "in/right_small.png", left(cv::Rect(0, 0, 60, 50)).clone());
  ExpectDataError([&] { RunStereo(bad); }, "right_small.png");
  bad.right = JoinPath(dir, "in/missing.png");
  ExpectDataError([&] { RunStereo(bad); }, "missing.png");
  bad.right = r;
  bad.matcher.weights = JoinPath(dir, "in/left.png");  // not a checkpoint
  EXPECT_THROW(RunStereo(bad), Error);
  bad.matcher.weights = weights;
  bad.focal = 0;
  bad.baseline = 0;
  bad.calib = JoinPath(dir, "in/no_calib.txt");
  ExpectDataError([&] { RunStereo(bad); }, "no_calib.txt");
  EXPECT_FALSE(fs::exists(bad.output_dir));
}

}  // namespace
}  // namespace igev::stereo
