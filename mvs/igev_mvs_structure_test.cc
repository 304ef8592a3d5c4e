// The IGEV-MVS module's state_dict structure against the authors' (no weights needed): names,
// shapes and order of ../shared/docs/igev_mvs_state_dict.txt, plus counts that hold without it.
#include <fstream>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "io/base/check.h"
#include "mvs/igev_mvs.h"
#include "stereo/core/module_util.h"
#include "tests/testing.h"

namespace igev::mvs {
namespace {

std::string ShapeString(const torch::Tensor& t) {
  std::ostringstream s;
  s << "[";
  for (int64_t i = 0; i < t.dim(); ++i) s << (i ? "," : "") << t.size(i);
  s << "]";
  return s.str();
}

TEST(IGEVMVSStructure, CountsMatchThePythonModel) {
  IGEVMVS net;
  const auto state = core::StateDictTensors(*net);
  // 509 state_dict entries, 72 of them num_batches_tracked (reference §5); 7,267,493 parameters
  // including the 2 unused ones of cost_agg.conv1_up.bn (reference §3).
  EXPECT_EQ(state.size(), 509u);
  int batches_tracked = 0;
  for (const auto& [name, tensor] : state) {
    const std::string suffix = "num_batches_tracked";
    if (name.size() > suffix.size() && name.compare(name.size() - suffix.size(), suffix.size(), suffix) == 0) {
      ++batches_tracked;
      EXPECT_EQ(tensor.scalar_type(), torch::kLong) << name;
      EXPECT_EQ(tensor.dim(), 0) << name;
    }
  }
  EXPECT_EQ(batches_tracked, 72);
  EXPECT_EQ(core::CountParameters(*net), 7267493);
  EXPECT_EQ(state.front().first, "update_block.encoder.convc1.weight");
  EXPECT_EQ(state.back().first, "spx_gru.0.bias");
}

TEST(IGEVMVSStructure, NamesShapesAndOrderMatchManifest) {
  IGEV_SHARED_OR_SKIP(manifest_path, "docs/igev_mvs_state_dict.txt");
  std::ifstream in(manifest_path);
  ASSERT_TRUE(in.good());
  std::vector<std::pair<std::string, std::string>> expected;
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty()) continue;
    const size_t space = line.find(' ');
    ASSERT_NE(space, std::string::npos) << line;
    expected.emplace_back(line.substr(0, space), line.substr(space + 1));
  }
  IGEVMVS net;
  const auto state = core::StateDictTensors(*net);
  ASSERT_EQ(state.size(), expected.size());
  for (size_t i = 0; i < state.size(); ++i) {
    EXPECT_EQ(state[i].first, expected[i].first) << "entry " << i;
    EXPECT_EQ(ShapeString(state[i].second), expected[i].second) << state[i].first;
  }
}

TEST(IGEVMVSStructure, TimmVariantHasTheSameStructure) {
  IGEVMVSOptions options;
  options.stem_activation = core::StemActivation::kNone;
  IGEVMVS a(options), b;
  const auto sa = core::StateDictTensors(*a), sb = core::StateDictTensors(*b);
  ASSERT_EQ(sa.size(), sb.size());
  for (size_t i = 0; i < sa.size(); ++i) EXPECT_EQ(sa[i].first, sb[i].first);
}

TEST(IGEVMVSStructure, OptionsAreChecked) {
  IGEVMVSOptions options;
  options.num_samples = 60;
  EXPECT_THROW(IGEVMVS{options}, igev::Error);
  options = IGEVMVSOptions();
  options.iterations = 0;
  EXPECT_THROW(IGEVMVS{options}, igev::Error);
}

}  // namespace
}  // namespace igev::mvs
