#include "eval/stereo_metrics_run.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>

#include <nlohmann/json.hpp>
#include <opencv2/imgproc.hpp>

#include "io/base/check.h"
#include "io/base/file_util.h"
#include "io/image_io.h"
#include "tests/testing.h"

namespace igev::eval {
namespace {
namespace fs = std::filesystem;

// Returns the GT itself (holes filled), so every metric must be 0.
class OracleMethod : public StereoMethod {
 public:
  std::string name() const override { return "oracle"; }
  std::string description() const override { return "ground truth with holes filled"; }
  cv::Mat Compute(const cv::Mat&, const cv::Mat&, const io::StereoSampleInfo& info) override {
    cv::Mat d = io::LoadStereoSample(info).gt.clone();
    FillInvalidBackground(&d);
    return d;
  }
};

// Returns a map of the wrong size: must be recorded as a failure, not crash the run.
class BrokenMethod : public StereoMethod {
 public:
  std::string name() const override { return "broken"; }
  std::string description() const override { return "wrong output size"; }
  cv::Mat Compute(const cv::Mat& left, const cv::Mat&, const io::StereoSampleInfo&) override {
    return cv::Mat::zeros(left.rows / 2, left.cols, CV_32FC1);
  }
};

int CountLines(const std::string& text, const std::string& needle) {
  std::istringstream in(text);
  std::string line;
  int n = 0;
  while (std::getline(in, line)) n += line.find(needle) != std::string::npos ? 1 : 0;
  return n;
}

TEST(StereoEvalRun, MiddleburyWithSgbmOracleAndBrokenMethod) {
  IGEV_SHARED_OR_SKIP(root, "data/middlebury2014-Q");
  const std::string out = testing::CreateTestDir("stereo_eval_run");
  StereoEvalOptions options;
  options.dataset = io::StereoDataset::kMiddlebury2014;
  options.root = root;
  options.out_dir = out;
  options.only_pairs = {"Teddy", "ArtL"};
  SgbmStereoMethod sgbm(SgbmOptions{}, options.dataset);
  OracleMethod oracle;
  BrokenMethod broken;
  const StereoEvalReport report = RunStereoEval(options, {&sgbm, &oracle, &broken});

  ASSERT_EQ(report.pairs.size(), 2u);
  EXPECT_EQ(report.pairs[0], "Teddy");
  ASSERT_EQ(report.results.size(), 6u);
  EXPECT_EQ(report.num_failed, 2);  // broken, on both pairs
  ASSERT_EQ(report.summaries.size(), 3u);
  const StereoMethodSummary& s = report.summaries[0];
  const StereoMethodSummary& o = report.summaries[1];
  EXPECT_EQ(s.num_ok, 2);
  EXPECT_TRUE(s.has_noc);
  EXPECT_EQ(s.mean_noc.num_pixels, 146765 + 72963);
  EXPECT_LT(s.mean_noc.bad[1], 20.0);
  EXPECT_GT(s.mean_noc.bad[1], 1.0);
  EXPECT_EQ(o.mean_all.epe, 0.0);
  EXPECT_EQ(o.pooled_noc.bad[0], 0.0);
  EXPECT_EQ(report.summaries[2].num_failed, 2);
  EXPECT_NE(report.results[2].error.find("expected CV_32FC1"), std::string::npos) << report.results[2].error;

  // The summaries are the library's aggregations of the per-pair results.
  std::vector<StereoErrorCounts> noc;
  for (const StereoPairResult& r : report.results) {
    if (r.method == "sgbm") noc.push_back(r.errors.noc);
  }
  EXPECT_DOUBLE_EQ(s.mean_noc.epe, MeanOfImages(noc).epe);
  EXPECT_DOUBLE_EQ(s.pooled_noc.bad[1], Pooled(noc).bad[1]);
  EXPECT_NE(s.mean_noc.epe, s.pooled_noc.epe);

  // Tables.
  const std::string md = ReadFileText(JoinPath(out, "stereo_eval.md"));
  EXPECT_NE(md.find("bad-2 (noc, mean)"), std::string::npos);
  EXPECT_NE(md.find("EPE (noc, mean)"), std::string::npos);
  EXPECT_NE(md.find("StereoSGBM"), std::string::npos);
  const std::string csv = ReadFileText(JoinPath(out, "stereo_eval.csv"));
  EXPECT_EQ(CountLines(csv, ",sgbm,"), 2 * 2 + 4);  // (all, noc) per pair + 4 mean rows
  EXPECT_EQ(CountLines(csv, "failed"), 2);
  const nlohmann::json j = nlohmann::json::parse(ReadFileText(JoinPath(out, "stereo_eval.json")));
  EXPECT_EQ(j["dataset"], "middlebury2014");
  EXPECT_EQ(j["summaries"][0]["authors_headline"][0]["metric"], "bad-2");
  EXPECT_EQ(j["summaries"][0]["authors_headline"][0]["region"], "noc");
  EXPECT_DOUBLE_EQ(j["summaries"][0]["authors_headline"][0]["value"].get<double>(), s.mean_noc.bad[1]);
  EXPECT_EQ(j["num_failed"], 2);

  // Maps: the oracle's error map is black exactly where there is no GT.
  const io::StereoSample teddy = io::LoadStereoSample(io::ListStereoSamples(options.dataset, root)[3]);
  const cv::Mat err = io::ReadImageRgb(JoinPath(out, "oracle/Teddy_error.png"));
  ASSERT_EQ(err.size(), teddy.gt.size());
  cv::Mat gray;
  cv::cvtColor(err, gray, cv::COLOR_RGB2GRAY);
  EXPECT_EQ(cv::countNonZero(gray), cv::countNonZero(teddy.valid));
  const cv::Mat disp16 = io::ReadImage16(JoinPath(out, "sgbm/Teddy_disp16.png"));
  EXPECT_EQ(disp16.size(), teddy.gt.size());
  EXPECT_GT(cv::countNonZero(disp16), 0.99 * disp16.total());  // dense SGBM; Teddy's GT is >= 12 px
  EXPECT_TRUE(FileExists(JoinPath(out, "sgbm/ArtL_disp.png")));
  EXPECT_TRUE(FileExists(JoinPath(out, "gt/ArtL_disp.png")));
  EXPECT_FALSE(FileExists(JoinPath(out, "broken/ArtL_disp.png")));
}

TEST(StereoEvalRun, UnreadablePairIsReportedAndTheRunContinues) {
  IGEV_SHARED_OR_SKIP(src, "data/middlebury2014-Q");
  const std::string root = testing::CreateTestDir("stereo_eval_run_broken");
  for (const char* scene : {"ArtL", "Teddy"}) {
    fs::create_directories(JoinPath(root, scene));
    for (const auto& e : fs::directory_iterator(JoinPath(src, scene))) {
      fs::copy_file(e.path(), fs::path(JoinPath(root, scene)) / e.path().filename());
    }
  }
  fs::permissions(JoinPath(root, "ArtL/disp0GT.pfm"), fs::perms::owner_write, fs::perm_options::add);
  fs::resize_file(JoinPath(root, "ArtL/disp0GT.pfm"), 100);
  StereoEvalOptions options;
  options.root = root;
  options.write_maps = false;
  SgbmStereoMethod sgbm(SgbmOptions{}, options.dataset);
  const StereoEvalReport report = RunStereoEval(options, {&sgbm});
  ASSERT_EQ(report.results.size(), 2u);
  EXPECT_FALSE(report.results[0].ok);
  EXPECT_NE(report.results[0].error.find("disp0GT.pfm"), std::string::npos) << report.results[0].error;
  EXPECT_TRUE(report.results[1].ok);
  EXPECT_EQ(report.summaries[0].num_ok, 1);
  EXPECT_EQ(report.num_failed, 1);
  EXPECT_NE(StereoReportMarkdown(report).find("failed"), std::string::npos);

  options.only_pairs = {"Nope"};
  EXPECT_THROW(RunStereoEval(options, {&sgbm}), DataError);
  options.only_pairs.clear();
  options.root = JoinPath(root, "missing");
  EXPECT_THROW(RunStereoEval(options, {&sgbm}), DataError);
  options.root = root;
  EXPECT_THROW(RunStereoEval(options, {}), Error);
}

}  // namespace
}  // namespace igev::eval
