#include "stereo/core/state_dict.h"

#include <gtest/gtest.h>
#include <torch/torch.h>

#include <fstream>
#include <sstream>

#include "io/base/check.h"
#include "io/base/file_util.h"
#include "tests/testing.h"

namespace igev::core {
namespace {

namespace nn = torch::nn;

// A miniature of the real networks' structure: names like IGEV's, a Sequential with a
// parameter-free slot, a bias-free conv (LibTorch registers an undefined bias), BatchNorm buffers,
// and IGEV-Stereo's ResidualBlock alias (norm3 is also downsample.1).
struct ResidualBlockImpl : nn::Module {
  ResidualBlockImpl() {
    conv1 = register_module("conv1", nn::Conv2d(nn::Conv2dOptions(8, 16, 3).padding(1)));
    norm1 = register_module("norm1", nn::BatchNorm2d(16));
    norm3 = register_module("norm3", nn::BatchNorm2d(16));
    downsample = register_module("downsample", nn::Sequential(nn::Conv2d(nn::Conv2dOptions(8, 16, 1)), norm3));
  }
  nn::Conv2d conv1{nullptr};
  nn::BatchNorm2d norm1{nullptr}, norm3{nullptr};
  nn::Sequential downsample{nullptr};
};
TORCH_MODULE(ResidualBlock);

struct TinyNetImpl : nn::Module {
  explicit TinyNetImpl(int64_t out_channels = 4) {
    conv_stem = register_module("conv_stem", nn::Conv2d(nn::Conv2dOptions(3, 8, 3).padding(1).bias(false)));
    bn1 = register_module("bn1", nn::BatchNorm2d(8));
    layer1 = register_module("layer1", ResidualBlock());
    head = register_module("head", nn::Sequential(nn::ReLU(), nn::Conv2d(nn::Conv2dOptions(16, out_channels, 1))));
  }
  nn::Conv2d conv_stem{nullptr};
  nn::BatchNorm2d bn1{nullptr};
  ResidualBlock layer1{nullptr};
  nn::Sequential head{nullptr};
};
TORCH_MODULE(TinyNet);

// Random values everywhere, buffers included, so that a missed copy shows.
void Randomize(nn::Module& module, int64_t num_batches) {
  torch::NoGradGuard no_grad;
  for (auto& p : module.named_parameters()) p.value().normal_();
  for (auto& b : module.named_buffers()) {
    if (b.key().find("num_batches_tracked") != std::string::npos) {
      b.value().fill_(num_batches);
    } else {
      b.value().uniform_(0.5, 2.0);
    }
  }
}

std::string TestFile(const std::string& name) {
  static const std::string dir = testing::CreateTestDir("state_dict");
  return JoinPath(dir, name);
}

TEST(StateDict, ModuleStateDictFollowsPythonOrderAndAliases) {
  TinyNet net;
  std::vector<std::string> names;
  for (const auto& [name, t] : ModuleStateDict(*net)) names.push_back(name);
  const std::vector<std::string> expected = {
      "conv_stem.weight",  // no bias: the undefined tensor is skipped
      "bn1.weight", "bn1.bias", "bn1.running_mean", "bn1.running_var", "bn1.num_batches_tracked",
      "layer1.conv1.weight", "layer1.conv1.bias",
      "layer1.norm1.weight", "layer1.norm1.bias", "layer1.norm1.running_mean", "layer1.norm1.running_var",
      "layer1.norm1.num_batches_tracked",
      "layer1.norm3.weight", "layer1.norm3.bias", "layer1.norm3.running_mean", "layer1.norm3.running_var",
      "layer1.norm3.num_batches_tracked",
      "layer1.downsample.0.weight", "layer1.downsample.0.bias",
      "layer1.downsample.1.weight", "layer1.downsample.1.bias", "layer1.downsample.1.running_mean",
      "layer1.downsample.1.running_var", "layer1.downsample.1.num_batches_tracked",
      "head.1.weight", "head.1.bias"};
  EXPECT_EQ(names, expected);
}

TEST(StateDict, SaveThenLoadIsBitExactAndStrict) {
  torch::manual_seed(1);
  TinyNet a;
  Randomize(*a, 7);
  for (const std::string wrap : {"model", ""}) {
    const std::string path = TestFile("tiny_" + wrap + ".pth");
    SaveCheckpoint(path, *a, "module.", wrap);
    // As written: every name carries the prefix.
    for (const auto& [name, record] : ckpt::ReadStateDict(path)) EXPECT_EQ(name.rfind("module.", 0), 0u) << name;
    const NamedTorchTensors loaded = LoadCheckpoint(path);
    const NamedTorchTensors original = ModuleStateDict(*a);
    ASSERT_EQ(loaded.size(), original.size());
    for (size_t i = 0; i < loaded.size(); ++i) {
      EXPECT_EQ(loaded[i].first, original[i].first);
      EXPECT_EQ(loaded[i].second.scalar_type(), original[i].second.scalar_type()) << loaded[i].first;
      EXPECT_TRUE(torch::equal(loaded[i].second, original[i].second)) << loaded[i].first;
    }
    EXPECT_TRUE(CompareStateDict(*a, loaded).ok()) << CompareStateDict(*a, loaded).Report();

    torch::manual_seed(2);
    TinyNet b;
    Randomize(*b, 0);
    LoadStateDictStrict(*b, loaded, path);
    const NamedTorchTensors in_b = ModuleStateDict(*b);
    for (size_t i = 0; i < in_b.size(); ++i) {
      EXPECT_TRUE(torch::equal(in_b[i].second, original[i].second)) << in_b[i].first;
    }
    // The loaded module computes what the original does.
    a->eval();
    b->eval();
    const torch::Tensor x = torch::randn({1, 3, 8, 8});
    torch::NoGradGuard no_grad;
    auto forward = [&](TinyNet& n) {
      torch::Tensor y = n->bn1(n->conv_stem(x));
      y = n->layer1->norm1(n->layer1->conv1(y)) + n->layer1->downsample->forward(y);
      return n->head->forward(y);
    };
    EXPECT_TRUE(torch::equal(forward(a), forward(b)));
  }
}

TEST(StateDict, StrictLoadReportsEveryMismatchByName) {
  torch::manual_seed(3);
  TinyNet net;
  NamedTorchTensors tensors = ModuleStateDict(*net);
  for (auto& [name, t] : tensors) t = t.clone();
  // Drop two keys, add one, reshape one, give an integer buffer a float value.
  tensors.erase(tensors.begin() + 1);  // bn1.weight
  tensors.pop_back();                  // head.1.bias
  tensors.emplace_back("head.2.weight", torch::zeros({4}));
  for (auto& [name, t] : tensors) {
    if (name == "layer1.conv1.weight") t = torch::zeros({16, 8, 1, 1});
    if (name == "bn1.num_batches_tracked") t = torch::zeros({}, torch::kFloat32);
  }
  const StateDictMismatch m = CompareStateDict(*net, tensors);
  EXPECT_FALSE(m.ok());
  EXPECT_EQ(m.missing, (std::vector<std::string>{"bn1.weight", "head.1.bias"}));
  EXPECT_EQ(m.unexpected, (std::vector<std::string>{"head.2.weight"}));
  EXPECT_EQ(m.shape_mismatches, (std::vector<std::string>{"layer1.conv1.weight: expected [16,8,3,3] got [16,8,1,1]"}));
  EXPECT_EQ(m.dtype_mismatches, (std::vector<std::string>{"bn1.num_batches_tracked: expected Long got Float"}));

  const torch::Tensor before = net->conv_stem->weight.clone();
  try {
    LoadStateDictStrict(*net, tensors, "ckpt.pth");
    FAIL() << "no error";
  } catch (const Error& e) {
    const std::string what = e.what();
    EXPECT_EQ(what.rfind("ckpt.pth: ", 0), 0u) << what;
    for (const char* needle : {"missing key: bn1.weight", "missing key: head.1.bias", "unexpected key: head.2.weight",
                               "shape mismatch: layer1.conv1.weight: expected [16,8,3,3] got [16,8,1,1]",
                               "dtype mismatch: bn1.num_batches_tracked"}) {
      EXPECT_NE(what.find(needle), std::string::npos) << needle << " not in " << what;
    }
  }
  // Nothing was copied.
  EXPECT_TRUE(torch::equal(net->conv_stem->weight, before));
  // Duplicated keys are reported too.
  NamedTorchTensors twice = ModuleStateDict(*net);
  twice.push_back(twice.front());
  EXPECT_EQ(CompareStateDict(*net, twice).unexpected, (std::vector<std::string>{"conv_stem.weight (given twice)"}));
}

TEST(StateDict, HalfPrecisionCheckpointLoadsIntoFloatModule) {
  torch::manual_seed(4);
  TinyNet a;
  Randomize(*a, 3);
  ckpt::NamedTensors records;
  for (const auto& [name, t] : ModuleStateDict(*a)) {
    records.emplace_back("module." + name, FromTorch(t.is_floating_point() ? t.to(torch::kFloat16) : t));
  }
  const std::string path = TestFile("half.pth");
  ckpt::WriteStateDict(path, records);
  const NamedTorchTensors loaded = LoadCheckpoint(path);
  EXPECT_EQ(loaded.front().second.scalar_type(), torch::kFloat16);
  TinyNet b;
  LoadStateDictStrict(*b, loaded, path);
  EXPECT_EQ(b->conv_stem->weight.scalar_type(), torch::kFloat32);
  EXPECT_TRUE(torch::equal(b->conv_stem->weight, a->conv_stem->weight.to(torch::kFloat16).to(torch::kFloat32)));
  EXPECT_EQ(b->bn1->num_batches_tracked.item<int64_t>(), 3);
  EXPECT_EQ(NotLoadedExactly(*b, loaded), std::vector<std::string>{});
  // A parameter changed after loading, and a buffer, are reported by name.
  {
    torch::NoGradGuard no_grad;
    b->conv_stem->weight.view(-1)[0].add_(1e-3);
    b->bn1->running_mean.view(-1)[1].add_(1e-3);
  }
  EXPECT_EQ(NotLoadedExactly(*b, loaded), (std::vector<std::string>{"conv_stem.weight", "bn1.running_mean"}));
}

TEST(StateDict, WarmStartCopiesOnlyMatchingNamesAndShapes) {
  // A net whose head has another width (as IGEV-MVS's heads differ from IGEV-Stereo's): the stem and
  // the residual block are copied, the head's weight/bias of another shape are skipped and keep
  // their initialisation; a prefix list narrows the copy further.
  TinyNet source(/*out_channels=*/6);
  Randomize(*source, 7);
  const NamedTorchTensors tensors = ModuleStateDict(*source);
  TinyNet target(/*out_channels=*/4);
  const torch::Tensor head_before = target->head[1]->as<nn::Conv2d>()->weight.clone();
  const PartialLoad all = LoadStateDictMatching(*target, tensors);
  EXPECT_EQ(all.skipped, (std::vector<std::string>{"head.1.weight", "head.1.bias"}));
  EXPECT_EQ(all.untouched, (std::vector<std::string>{"head.1.weight", "head.1.bias"}));
  EXPECT_EQ(all.loaded.size() + 2, tensors.size());
  EXPECT_TRUE(torch::equal(target->conv_stem->weight, source->conv_stem->weight));
  EXPECT_TRUE(torch::equal(target->layer1->norm3->running_var, source->layer1->norm3->running_var));
  EXPECT_EQ(target->bn1->num_batches_tracked.item<int64_t>(), 7);
  EXPECT_TRUE(torch::equal(target->head[1]->as<nn::Conv2d>()->weight, head_before));

  // A file that names the aliased BatchNorm only as norm3 (not downsample.1) still loads it: its
  // downsample.1 entries share norm3's tensors, so they are neither untouched nor left behind.
  NamedTorchTensors without_alias;
  for (const auto& [name, t] : tensors) {
    if (name.rfind("layer1.downsample.1.", 0) != 0) without_alias.emplace_back(name, t);
  }
  ASSERT_LT(without_alias.size(), tensors.size());
  TinyNet fresh(/*out_channels=*/6);
  const PartialLoad by_one_name = LoadStateDictMatching(*fresh, without_alias);
  EXPECT_TRUE(by_one_name.skipped.empty());
  EXPECT_TRUE(by_one_name.untouched.empty());
  EXPECT_TRUE(torch::equal(fresh->layer1->downsample[1]->as<nn::BatchNorm2d>()->running_var,
                           source->layer1->norm3->running_var));

  TinyNet narrow(/*out_channels=*/6);
  const torch::Tensor conv1_before = narrow->layer1->conv1->weight.clone();
  const PartialLoad stem_only = LoadStateDictMatching(*narrow, tensors, {"conv_stem.", "bn1."});
  EXPECT_EQ(stem_only.loaded,
            (std::vector<std::string>{"conv_stem.weight", "bn1.weight", "bn1.bias", "bn1.running_mean",
                                      "bn1.running_var", "bn1.num_batches_tracked"}));
  EXPECT_TRUE(stem_only.skipped.empty());
  EXPECT_TRUE(torch::equal(narrow->conv_stem->weight, source->conv_stem->weight));
  EXPECT_TRUE(torch::equal(narrow->layer1->conv1->weight, conv1_before));
}

TEST(StateDict, ToTorchHonoursViewsAndDtypes) {
  // A 3x4 float storage viewed transposed from offset 1: elements 1,5,9 / 2,6,10 / ...
  auto bytes = std::make_shared<std::vector<uint8_t>>(4 * 13);
  for (int i = 0; i < 13; ++i) {
    const float v = static_cast<float>(i);
    std::memcpy(bytes->data() + 4 * i, &v, 4);
  }
  ckpt::TensorRecord r;
  r.sizes = {3, 3};
  r.strides = {1, 4};
  r.storage_offset = 1;
  r.storage = bytes;
  const torch::Tensor t = ToTorch(r);
  EXPECT_TRUE(t.is_contiguous());
  const torch::Tensor expected = torch::tensor({1.f, 5.f, 9.f, 2.f, 6.f, 10.f, 3.f, 7.f, 11.f}).view({3, 3});
  EXPECT_TRUE(torch::equal(t, expected));
  // bf16 and fp16 keep their dtype and bits.
  for (torch::Dtype dtype : {torch::kBFloat16, torch::kFloat16, torch::kInt8, torch::kBool, torch::kFloat64}) {
    const torch::Tensor src = (torch::randn({2, 5}) * 3).to(dtype);
    const torch::Tensor back = ToTorch(FromTorch(src));
    EXPECT_EQ(back.scalar_type(), dtype);
    EXPECT_TRUE(torch::equal(back, src));
  }
  // A view past the end of its storage is refused.
  r.sizes = {3, 4};
  EXPECT_THROW(ToTorch(r), Error);
}

// The writer's archive is read by PyTorch's own C++ reader (miniz, CRC checks): a plain dict, since
// LibTorch's pickle_load cannot build OrderedDicts.
TEST(StateDict, WrittenTensorDictIsReadByTorchPickleLoad) {
  torch::manual_seed(5);
  ckpt::NamedTensors records;
  records.emplace_back("a", FromTorch(torch::randn({3, 4, 5})));
  records.emplace_back("b", FromTorch(torch::arange(10, torch::kInt64)));
  records.emplace_back("c", FromTorch(torch::randn({2}).to(torch::kFloat16)));
  const std::string path = TestFile("plain.pt");
  ckpt::WriteTensorDict(path, records);
  const std::vector<uint8_t> bytes = ReadFileBytes(path);
  const torch::IValue value = torch::pickle_load(std::vector<char>(bytes.begin(), bytes.end()));
  ASSERT_TRUE(value.isGenericDict());
  const auto dict = value.toGenericDict();
  ASSERT_EQ(dict.size(), records.size());
  for (const auto& [name, record] : records) {
    EXPECT_TRUE(torch::equal(dict.at(name).toTensor(), ToTorch(record))) << name;
  }
}

TEST(StateDict, StrippedNameCollisionIsAnError) {
  ckpt::NamedTensors records;
  records.emplace_back("module.w", FromTorch(torch::zeros({1})));
  records.emplace_back("w", FromTorch(torch::zeros({1})));
  const std::string path = TestFile("collide.pth");
  ckpt::WriteStateDict(path, records);
  EXPECT_THROW(LoadCheckpoint(path), DataError);
  EXPECT_EQ(LoadCheckpoint(path, "").size(), 2u);
}

std::string ReadText(const std::string& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

TEST(StateDict, LoadsFixtureCheckpoints) {
  IGEV_SHARED_OR_SKIP(mvs, "fixtures/igev_mvs/weights.ckpt");
  IGEV_SHARED_OR_SKIP(stereo, "fixtures/igev_stereo/weights.pth");
  IGEV_SHARED_OR_SKIP(mvs_manifest, "docs/igev_mvs_state_dict.txt");
  IGEV_SHARED_OR_SKIP(stereo_manifest, "docs/igev_stereo_state_dict.txt");
  const NamedTorchTensors m = LoadCheckpoint(mvs);
  const NamedTorchTensors s = LoadCheckpoint(stereo);
  EXPECT_EQ(m.size(), 509u);
  EXPECT_EQ(s.size(), 770u);
  EXPECT_EQ(FormatManifest(m), ReadText(mvs_manifest));
  EXPECT_EQ(FormatManifest(s), ReadText(stereo_manifest));
  int64_t values = 0;
  for (const auto& [name, t] : s) {
    values += t.numel();
    if (name.find("num_batches_tracked") != std::string::npos) {
      EXPECT_EQ(t.scalar_type(), torch::kInt64);
      EXPECT_EQ(t.dim(), 0);
    } else {
      EXPECT_EQ(t.scalar_type(), torch::kFloat32) << name;
    }
  }
  EXPECT_EQ(values, 12636463);
}

// PyTorch's reader gives the same tensors, bit for bit.
void ExpectSameAsPickleLoad(const std::string& path, const std::map<std::string, torch::Tensor>& tensors) {
  const std::vector<uint8_t> bytes = ReadFileBytes(path);
  const auto dict = torch::pickle_load(std::vector<char>(bytes.begin(), bytes.end())).toGenericDict();
  size_t reference_tensors = 0;
  for (const auto& entry : dict) {
    if (!entry.value().isTensor()) continue;  // python scalars are skipped by our reader
    ++reference_tensors;
    const std::string name = entry.key().toStringRef();
    const torch::Tensor reference = entry.value().toTensor();
    ASSERT_TRUE(tensors.count(name)) << name;
    EXPECT_EQ(tensors.at(name).scalar_type(), reference.scalar_type()) << name;
    EXPECT_EQ(tensors.at(name).sizes(), reference.sizes()) << name;
    EXPECT_TRUE(torch::equal(tensors.at(name), reference)) << name;
  }
  EXPECT_EQ(reference_tensors, tensors.size());
}

TEST(StateDict, LoadTensorFileMatchesTorchPickleLoad) {
  IGEV_SHARED_OR_SKIP(path, "fixtures/igev_mvs/case_b.pt");
  IGEV_SHARED_OR_SKIP(description, "fixtures/igev_mvs/case_b.txt");
  const std::map<std::string, torch::Tensor> tensors = LoadTensorFile(path);
  // Names and shapes as case_b.txt lists them: "name (d0, d1, ...) dtype mean=.. absmax=..".
  std::ifstream in(description);
  std::string line;
  size_t listed = 0;
  while (std::getline(in, line)) {
    const size_t open = line.find(" (");
    if (open == std::string::npos || line.find("mean=") == std::string::npos) continue;
    const std::string name = line.substr(0, open);
    ASSERT_TRUE(tensors.count(name)) << name;
    std::ostringstream shape;
    shape << "(";
    const auto sizes = tensors.at(name).sizes();
    for (size_t d = 0; d < sizes.size(); ++d) shape << (d ? ", " : "") << sizes[d];
    shape << (sizes.size() == 1 ? ",)" : ")");
    EXPECT_EQ(line.substr(open + 1, shape.str().size()), shape.str()) << line;
    ++listed;
  }
  EXPECT_EQ(listed, 13u);
  EXPECT_EQ(tensors.size(), listed);
  ExpectSameAsPickleLoad(path, tensors);
}

// Every plain-dict fixture reads the same with our reader as with PyTorch's.
TEST(StateDict, AllFixtureTensorFilesMatchTorchPickleLoad) {
  IGEV_SHARED_OR_SKIP(fixtures, "fixtures");
  int checked = 0;
  for (const char* relative : {"igev_mvs/case_a.pt", "igev_mvs/case_b.pt", "igev_mvs/train_step.pt",
                               "igev_mvs_timm054/case_b.pt", "igev_stereo/case_a.pt", "igev_stereo/case_b.pt",
                               "igev_stereo/train_step.pt"}) {
    const std::string path = JoinPath(fixtures, relative);
    if (!FileExists(path)) {
      ADD_FAILURE() << "fixture missing: " << path;
      continue;
    }
    SCOPED_TRACE(path);
    ExpectSameAsPickleLoad(path, LoadTensorFile(path));
    ++checked;
  }
  EXPECT_EQ(checked, 7);
}

}  // namespace
}  // namespace igev::core
