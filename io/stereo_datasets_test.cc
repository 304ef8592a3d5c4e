// Readers and layouts on ../shared/data. The pixel counts, maxima and sums below were computed
// outside the project with an independent PNG/PFM decoder (zlib + struct), not with this code.
#include "io/stereo_datasets.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <sstream>

#include "io/base/check.h"
#include "io/image_io.h"
#include "tests/testing.h"

namespace igev::io {
namespace {
namespace fs = std::filesystem;

double MaxFinite(const cv::Mat& m) {
  double hi = -1;
  for (int r = 0; r < m.rows; ++r) {
    for (int c = 0; c < m.cols; ++c) {
      if (std::isfinite(m.at<float>(r, c))) hi = std::max(hi, static_cast<double>(m.at<float>(r, c)));
    }
  }
  return hi;
}

double SumFinite(const cv::Mat& m) {
  double sum = 0;
  for (int r = 0; r < m.rows; ++r) {
    for (int c = 0; c < m.cols; ++c) {
      if (std::isfinite(m.at<float>(r, c))) sum += m.at<float>(r, c);
    }
  }
  return sum;
}

const StereoSampleInfo& Find(const std::vector<StereoSampleInfo>& infos, const std::string& name) {
  for (const auto& i : infos) {
    if (i.name == name) return i;
  }
  throw std::runtime_error("no sample " + name);
}

// Mean |L(x, y) − R(x − d·factor, y)| over GT pixels whose match lands inside the right image
// (grey levels, nearest pixel): the true scale gives the smallest photometric error.
double WarpError(const StereoSample& sample, double factor) {
  const cv::Mat left = ReadImageGray(sample.info.left_path), right = ReadImageGray(sample.info.right_path);
  double sum = 0;
  int64_t n = 0;
  for (int y = 0; y < left.rows; ++y) {
    for (int x = 0; x < left.cols; ++x) {
      const float d = sample.gt.at<float>(y, x);
      if (!std::isfinite(d)) continue;
      const int xr = static_cast<int>(std::lround(x - d * factor));
      if (xr < 0 || xr >= right.cols) continue;
      sum += std::abs(left.at<uint8_t>(y, x) - right.at<uint8_t>(y, xr));
      ++n;
    }
  }
  return n > 0 ? sum / n : 1e9;
}

void ExpectScaleIsBest(const StereoSample& sample) {
  const double at_scale = WarpError(sample, 1.0);
  EXPECT_LT(at_scale, WarpError(sample, 2.0)) << sample.info.name;
  EXPECT_LT(at_scale, WarpError(sample, 0.5)) << sample.info.name;
  EXPECT_LT(at_scale, WarpError(sample, 1.25)) << sample.info.name;
  EXPECT_LT(at_scale, WarpError(sample, 0.8)) << sample.info.name;
}

TEST(StereoDatasets, Middlebury2014) {
  IGEV_SHARED_OR_SKIP(root, "data/middlebury2014-Q");
  const auto infos = ListStereoSamples(StereoDataset::kMiddlebury2014, root);
  ASSERT_EQ(infos.size(), 4u);
  EXPECT_EQ(infos[0].name, "Adirondack");
  EXPECT_EQ(infos[3].name, "Teddy");
  const StereoSampleInfo& info = infos[0];
  EXPECT_EQ(info.gt_format, StereoGtFormat::kPfm);
  EXPECT_EQ(info.max_disparity, 72);  // calib.txt ndisp=73
  const StereoSample s = LoadStereoSample(info);
  EXPECT_EQ(s.gt.size(), cv::Size(718, 496));
  EXPECT_EQ(cv::countNonZero(s.valid), 354918);       // finite disp0GT.pfm = mask0nocc != 0
  EXPECT_EQ(cv::countNonZero(s.nonocc), 325114);      // mask0nocc == 255
  EXPECT_EQ(cv::countNonZero(s.nonocc & ~s.valid), 0);
  EXPECT_NEAR(MaxFinite(s.gt), 63.0448, 1e-3);
  ExpectScaleIsBest(s);
  const StereoSample teddy = LoadStereoSample(infos[3]);
  EXPECT_EQ(cv::countNonZero(teddy.valid), 164812);
  EXPECT_EQ(cv::countNonZero(teddy.nonocc), 146765);
}

TEST(StereoDatasets, MiddleburyV2ScalesAndMasks) {
  IGEV_SHARED_OR_SKIP(root, "data/middlebury-v2");
  const auto infos = ListStereoSamples(StereoDataset::kMiddlebury2001, root);
  ASSERT_EQ(infos.size(), 4u);
  struct Expected {
    const char* name;
    double scale;
    int all, noc;
    double max_gt;
  };
  // all = groundtruth > 0 and all.png == 255; noc additionally nonocc.png == 255. venus has GT
  // outside all.png (166222 pixels with GT, up to 19.75 px; 19.125 px inside); tsukuba's GT and
  // masks are palette PNGs.
  for (const Expected& e : {Expected{"cones", 4, 163321, 143926, 55.0}, Expected{"teddy", 4, 165344, 147651, 52.75},
                            Expected{"tsukuba", 16, 87696, 85438, 14.0}, Expected{"venus", 8, 150282, 147513, 19.125}}) {
    SCOPED_TRACE(e.name);
    const StereoSampleInfo& info = Find(infos, e.name);
    EXPECT_EQ(info.gt_format, StereoGtFormat::kPng8);
    EXPECT_EQ(info.gt_scale, e.scale);
    const StereoSample s = LoadStereoSample(info);
    EXPECT_EQ(cv::countNonZero(s.valid), e.all);
    EXPECT_EQ(cv::countNonZero(s.nonocc & s.valid), e.noc);
    EXPECT_DOUBLE_EQ(MaxFinite(s.gt), e.max_gt);
    // info.txt ndisp is the search range: it bounds the GT up to venus's 0.125 px overshoot.
    EXPECT_LE(MaxFinite(s.gt), info.max_disparity + 0.5);
    ExpectScaleIsBest(s);
  }
  EXPECT_EQ(Find(infos, "cones").max_disparity, 59);  // ndisp 59
}

TEST(StereoDatasets, Middlebury2005HalfSize) {
  IGEV_SHARED_OR_SKIP(root, "data/middlebury-2005-2006");
  const auto infos = ListStereoSamples(StereoDataset::kMiddlebury2001, root);
  ASSERT_EQ(infos.size(), 3u);
  struct Expected {
    const char* name;
    int width, valid, max_value;
    double sum_values;
  };
  for (const Expected& e : {Expected{"Cloth3", 626, 344585, 166, 37484918}, Expected{"Reindeer", 671, 370267, 201, 46131597},
                            Expected{"Wood2", 653, 355534, 217, 52138514}}) {
    SCOPED_TRACE(e.name);
    const StereoSampleInfo& info = Find(infos, e.name);
    EXPECT_EQ(info.gt_scale, 2);  // half size, derived from the width
    EXPECT_TRUE(info.nonocc_mask_path.empty());
    const StereoSample s = LoadStereoSample(info);
    EXPECT_EQ(s.gt.cols, e.width);
    EXPECT_EQ(cv::countNonZero(s.valid), e.valid);
    EXPECT_TRUE(s.nonocc.empty());
    EXPECT_DOUBLE_EQ(MaxFinite(s.gt), e.max_value / 2.0);
    EXPECT_NEAR(SumFinite(s.gt), e.sum_values / 2.0, 1e-6 * e.sum_values);
    ExpectScaleIsBest(s);
  }
  StereoDatasetOptions forced;
  forced.middlebury2005_scale = 3;
  EXPECT_EQ(ListStereoSamples(StereoDataset::kMiddlebury2001, root, forced)[0].gt_scale, 3);
}

TEST(StereoDatasets, Eth3d) {
  IGEV_SHARED_OR_SKIP(root, "data/eth3d-two-view");
  const auto infos = ListStereoSamples(StereoDataset::kEth3d, root);
  ASSERT_EQ(infos.size(), 2u);
  EXPECT_EQ(infos[0].name, "playground");
  EXPECT_EQ(infos[0].max_disparity, 0);  // calib ndisp = image width: no bound
  const StereoSample p = LoadStereoSample(infos[0]);
  EXPECT_EQ(p.gt.size(), cv::Size(941, 490));
  EXPECT_EQ(cv::countNonZero(p.valid), 228855);  // about half the pixels: inf = no GT
  EXPECT_TRUE(p.nonocc.empty());
  EXPECT_NEAR(MaxFinite(p.gt), 20.0012, 1e-3);
  ExpectScaleIsBest(p);
  const StereoSample t = LoadStereoSample(infos[1]);
  EXPECT_EQ(cv::countNonZero(t.valid), 164541);
  const MiddleburyCalib calib = ReadBenchmarkCalib(infos[0].calib_path);
  EXPECT_DOUBLE_EQ(calib.cam0[0], 542.019);
  EXPECT_DOUBLE_EQ(calib.baseline, 59.5549);
  EXPECT_EQ(calib.ndisp, 941);
}

TEST(StereoDatasets, Kitti2015) {
  IGEV_SHARED_OR_SKIP(root, "data/kitti2015");
  const auto infos = ListStereoSamples(StereoDataset::kKitti, root);
  ASSERT_EQ(infos.size(), 2u);
  EXPECT_EQ(infos[0].name, "kitti2015_000000_10");
  EXPECT_EQ(infos[0].gt_scale, 256);
  EXPECT_TRUE(infos[0].gt_noc_path.empty());  // no disp_noc_0 in the shared copy
  // The training folder itself is a valid root too.
  EXPECT_EQ(ListStereoSamples(StereoDataset::kKitti, root + "/training").size(), 2u);
  const StereoSample s = LoadStereoSample(infos[0]);
  EXPECT_EQ(s.gt.size(), cv::Size(1242, 375));
  EXPECT_EQ(cv::countNonZero(s.valid), 88975);  // sparse LiDAR
  EXPECT_NEAR(SumFinite(s.gt), 772818869 / 256.0, 1e-3);
  EXPECT_DOUBLE_EQ(MaxFinite(s.gt), 64.0859375);
  ExpectScaleIsBest(s);
  EXPECT_EQ(cv::countNonZero(LoadStereoSample(infos[1]).valid), 107175);
}

TEST(StereoDatasets, SceneFlow) {
  IGEV_SHARED_OR_SKIP(root, "data/sceneflow-flyingthings3d");
  const auto infos = ListStereoSamples(StereoDataset::kSceneFlow, root);  // only cleanpass here
  ASSERT_EQ(infos.size(), 1u);
  EXPECT_EQ(infos[0].name, "TRAIN_A_0000_0006");
  EXPECT_NE(infos[0].right_path.find("frames_cleanpass/TRAIN/A/0000/right/0006.png"), std::string::npos);
  EXPECT_NE(infos[0].gt_path.find("disparity/TRAIN/A/0000/left/0006.pfm"), std::string::npos);
  const StereoSample s = LoadStereoSample(infos[0]);
  EXPECT_EQ(cv::countNonZero(s.valid), 960 * 540);  // dense
  EXPECT_NEAR(MaxFinite(s.gt), 152.1189, 1e-3);
  ExpectScaleIsBest(s);
  StereoDatasetOptions finalpass;
  finalpass.sceneflow_pass = "frames_finalpass";
  EXPECT_THROW(ListStereoSamples(StereoDataset::kSceneFlow, root, finalpass), DataError);
}

// --- bad input ------------------------------------------------------------------------------------

void CopyDir(const std::string& from, const std::string& to) {
  fs::create_directories(to);
  for (const auto& entry : fs::directory_iterator(from)) {
    fs::copy_file(entry.path(), fs::path(to) / entry.path().filename());
    fs::permissions(fs::path(to) / entry.path().filename(), fs::perms::owner_write, fs::perm_options::add);
  }
}

// Replaces `to` with a writable copy of `from` (the shared files are read-only).
void CopyOver(const std::string& from, const std::string& to) {
  fs::remove(to);
  fs::copy_file(from, to);
  fs::permissions(to, fs::perms::owner_write, fs::perm_options::add);
}

std::string MessageOf(const std::function<void()>& f) {
  try {
    f();
  } catch (const DataError& e) {
    return e.what();
  }
  return "(no DataError)";
}

TEST(StereoDatasets, MissingFilesAndMasksAreNamed) {
  IGEV_SHARED_OR_SKIP(src, "data/middlebury2014-Q/ArtL");
  const std::string root = testing::CreateTestDir("stereo_datasets_missing");
  EXPECT_NE(MessageOf([&] { ListStereoSamples(StereoDataset::kMiddlebury2014, root + "/nope"); }).find("does not exist"),
            std::string::npos);
  EXPECT_NE(MessageOf([&] { ListStereoSamples(StereoDataset::kMiddlebury2014, root); }).find("no middlebury2014 pair"),
            std::string::npos);

  CopyDir(src, root + "/ArtL");
  fs::remove(root + "/ArtL/mask0nocc.png");
  const std::string msg = MessageOf([&] { ListStereoSamples(StereoDataset::kMiddlebury2014, root); });
  EXPECT_NE(msg.find("mask0nocc.png"), std::string::npos) << msg;
  StereoDatasetOptions lenient;
  lenient.require_masks = false;
  const auto infos = ListStereoSamples(StereoDataset::kMiddlebury2014, root, lenient);
  ASSERT_EQ(infos.size(), 1u);
  EXPECT_TRUE(LoadStereoSample(infos[0]).nonocc.empty());

  fs::remove(root + "/ArtL/im1.png");
  const std::string right = MessageOf([&] { ListStereoSamples(StereoDataset::kMiddlebury2014, root, lenient); });
  EXPECT_NE(right.find("im1.png"), std::string::npos) << right;
}

TEST(StereoDatasets, SizeMismatchAndCorruptFiles) {
  IGEV_SHARED_OR_SKIP(src, "data/middlebury2014-Q");
  const std::string root = testing::CreateTestDir("stereo_datasets_mismatch");
  CopyDir(src + "/ArtL", root + "/ArtL");
  // Teddy's GT (450x375) beside ArtL's images (347x277).
  CopyOver(src + "/Teddy/disp0GT.pfm", root + "/ArtL/disp0GT.pfm");
  const auto infos = ListStereoSamples(StereoDataset::kMiddlebury2014, root);
  std::string msg = MessageOf([&] { LoadStereoSample(infos[0]); });
  EXPECT_NE(msg.find("disp0GT.pfm"), std::string::npos) << msg;
  EXPECT_NE(msg.find("differs"), std::string::npos) << msg;

  // A mask of the wrong size.
  CopyOver(src + "/ArtL/disp0GT.pfm", root + "/ArtL/disp0GT.pfm");
  CopyOver(src + "/Teddy/mask0nocc.png", root + "/ArtL/mask0nocc.png");
  msg = MessageOf([&] { LoadStereoSample(infos[0]); });
  EXPECT_NE(msg.find("mask0nocc.png"), std::string::npos) << msg;

  // Right image of another size.
  CopyOver(src + "/ArtL/mask0nocc.png", root + "/ArtL/mask0nocc.png");
  CopyOver(src + "/Teddy/im1.png", root + "/ArtL/im1.png");
  msg = MessageOf([&] { LoadStereoSample(infos[0]); });
  EXPECT_NE(msg.find("im1.png"), std::string::npos) << msg;

  // Truncated PFM.
  CopyOver(src + "/ArtL/im1.png", root + "/ArtL/im1.png");
  fs::resize_file(root + "/ArtL/disp0GT.pfm", 1000);
  msg = MessageOf([&] { LoadStereoSample(infos[0]); });
  EXPECT_NE(msg.find("disp0GT.pfm"), std::string::npos) << msg;

  // KITTI GT that is not 16-bit.
  EXPECT_NE(MessageOf([&] { ReadKittiDisparity(src + "/ArtL/mask0nocc.png"); }).find("16-bit"), std::string::npos);
}

TEST(StereoDatasets, CalibAndInfoParsing) {
  std::istringstream good(
      "cam0=[1038.018 0 322.037; 0 1038.018 243.393; 0 0 1]\ncam1=[1038.018 0 375.308; 0 1038.018 243.393; 0 0 1]\n"
      "doffs=53.271\nbaseline=176.252\nwidth=718\nheight=496\nndisp=73\nisint=0\nvmin=8\nvmax=65\n"
      "dyavg=0.184\ndymax=0.423\n");
  const MiddleburyCalib c = ReadBenchmarkCalib(good, "calib.txt");
  EXPECT_DOUBLE_EQ(c.cam0[2], 322.037);
  EXPECT_DOUBLE_EQ(c.cam1[2], 375.308);
  EXPECT_DOUBLE_EQ(c.doffs, 53.271);
  EXPECT_EQ(c.width, 718);
  EXPECT_EQ(c.ndisp, 73);
  EXPECT_DOUBLE_EQ(c.vmax, 65);
  for (const char* bad : {"cam0=[1 0 0; 0 1 0]\nbaseline=1\nwidth=2\nheight=2\nndisp=4\n",       // 6 values
                          "cam0=[1 0 0; 0 1 0; 0 0 1]\nwidth=2\nheight=2\nndisp=4\n",             // no baseline
                          "cam0=[1 0 0; 0 1 0; 0 0 1]\nbaseline=-3\nwidth=2\nheight=2\nndisp=4\n",  // negative
                          "cam0=[1 0 0; 0 1 0; 0 0 1]\nbaseline=1\nwidth=x\nheight=2\nndisp=4\n",  // bad int
                          "this is not a calib file\n"}) {
    std::istringstream in(bad);
    EXPECT_THROW(ReadBenchmarkCalib(in, "calib.txt"), DataError) << bad;
  }
  std::istringstream info("16\n15\n");
  const MiddleburyV2Info v2 = ReadMiddleburyV2Info(info, "info.txt");
  EXPECT_EQ(v2.scale, 16);
  EXPECT_EQ(v2.ndisp, 15);
  for (const char* bad : {"", "0\n15\n", "4\n", "4\nabc\n"}) {
    std::istringstream in(bad);
    EXPECT_THROW(ReadMiddleburyV2Info(in, "info.txt"), DataError) << bad;
  }
  EXPECT_THROW(ReadBenchmarkCalib("/nonexistent/calib.txt"), DataError);
  EXPECT_EQ(ParseStereoDataset("eth3d"), StereoDataset::kEth3d);
  EXPECT_THROW(ParseStereoDataset("kitti2016"), Error);
}

}  // namespace
}  // namespace igev::io
