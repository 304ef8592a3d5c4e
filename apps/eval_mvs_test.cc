// igev_eval_mvs end to end on the shared tsukuba row: every method is scored and the tables are
// written; SGBM lands where it must; the MVS path runs with the fixture's weights; bad input fails
// naming the problem.
#include <gtest/gtest.h>

#include <cstdlib>
#include <fstream>

#include <nlohmann/json.hpp>

#include "io/base/file_util.h"
#include "tests/testing.h"

namespace {

using igev::FileExists;
using igev::JoinPath;

int RunEvalMvs(const std::string& args, const std::string& log) {
  const std::string cmd = std::string(IGEV_BIN_DIR) + "/igev_eval_mvs " + args + " > " + log + " 2>&1";
  return WEXITSTATUS(std::system(cmd.c_str()));
}

TEST(EvalMvs, ScoresEveryMethodOnTsukuba) {
  IGEV_SHARED_OR_SKIP(set, "data/middlebury-tsukuba-5view");
  IGEV_SHARED_OR_SKIP(weights, "fixtures/igev_mvs/weights.ckpt");
  IGEV_SHARED_OR_SKIP(mask, "data/middlebury-v2/tsukuba/all.png");
  const std::string out = igev::testing::CreateTestDir("eval_mvs");
  // Few iterations keep it quick; the fixture's random weights make the MVS row meaningless but
  // exercise the path (cameras, sources, depth range, depth map -> disparity).
  const int rc = RunEvalMvs("--set " + set + " --mask " + mask + " --weights " + weights +
                         " --iters 2 --threads 2 --out " + out,
                     JoinPath(out, "log.txt"));
  ASSERT_EQ(rc, 0) << igev::ReadFileText(JoinPath(out, "log.txt"));
  for (const char* f : {"mvs_eval.md", "mvs_eval.csv", "mvs_eval.json"}) {
    EXPECT_TRUE(FileExists(JoinPath(out, f))) << f;
  }
  std::ifstream in(JoinPath(out, "mvs_eval.json"));
  const nlohmann::json j = nlohmann::json::parse(in);
  ASSERT_EQ(j["results"].size(), 3u);
  std::map<std::string, nlohmann::json> by_method;
  for (const auto& r : j["results"]) {
    EXPECT_TRUE(r["ok"].get<bool>()) << r.dump();
    by_method[r["method"].get<std::string>()] = r;
  }
  ASSERT_TRUE(by_method.count("igev-mvs") && by_method.count("sgbm") && by_method.count("igev-stereo"));
  // SGBM on col3/col4: 4.4% bad-2 on the all mask when measured; a broken pair or GT would not.
  EXPECT_LT(by_method["sgbm"]["bad2"].get<double>(), 8.0);
  for (const auto& [name, r] : by_method) {
    EXPECT_TRUE(r["epe"].is_number()) << name;
    EXPECT_GT(r["pixels"].get<int64_t>(), 80000) << name;
  }
  // The cameras built for the network: depth range focal / [20, 2] at the default focal 400.
  EXPECT_DOUBLE_EQ(j["cameras"]["depth_min"].get<double>(), 20.0);
  EXPECT_DOUBLE_EQ(j["cameras"]["depth_max"].get<double>(), 200.0);
  const std::string set_dir = JoinPath(out, "middlebury-tsukuba-5view");
  EXPECT_TRUE(FileExists(JoinPath(set_dir, "igev-mvs_error.png")));
  EXPECT_TRUE(FileExists(JoinPath(set_dir, "work/igev-mvs/depth_maps/scene1.row3.col3.pfm")));
}

TEST(EvalMvs, BadInputFailsNamingIt) {
  const std::string out = igev::testing::CreateTestDir("eval_mvs_bad");
  const std::string missing = JoinPath(out, "no_such_set");
  EXPECT_EQ(RunEvalMvs("--set " + missing + " --method sgbm --out " + JoinPath(out, "o"), JoinPath(out, "log.txt")), 1);
  const std::string log = igev::ReadFileText(JoinPath(out, "log.txt"));
  EXPECT_NE(log.find("no_such_set"), std::string::npos) << log;
  EXPECT_EQ(RunEvalMvs("--set " + out + " --method sift --out " + JoinPath(out, "o"), JoinPath(out, "log2.txt")), 1);
  EXPECT_NE(igev::ReadFileText(JoinPath(out, "log2.txt")).find("sift"), std::string::npos);
}

}  // namespace
