#include "io/checkpoint/torch_archive.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <fstream>
#include <random>
#include <sstream>

#include "io/base/check.h"
#include "io/base/file_util.h"
#include "io/checkpoint/zip_archive.h"
#include "tests/testing.h"

namespace igev::ckpt {
namespace {

struct ManifestEntry {
  std::string name;
  std::vector<int64_t> shape;
};

// Parses "name [d0,d1,...]" lines (the ../shared/docs/igev_*_state_dict.txt manifests).
std::vector<ManifestEntry> ReadManifest(const std::string& path) {
  std::ifstream in(path);
  EXPECT_TRUE(in.good()) << path;
  std::vector<ManifestEntry> entries;
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty()) continue;
    const size_t space = line.find(' ');
    EXPECT_NE(space, std::string::npos) << line;
    ManifestEntry e;
    e.name = line.substr(0, space);
    std::string dims = line.substr(space + 1);
    EXPECT_TRUE(dims.size() >= 2 && dims.front() == '[' && dims.back() == ']') << line;
    dims = dims.substr(1, dims.size() - 2);
    std::stringstream ss(dims);
    std::string tok;
    while (std::getline(ss, tok, ',')) e.shape.push_back(std::stoll(tok));
    entries.push_back(e);
  }
  return entries;
}

std::string StripPrefix(const std::string& name, const std::string& prefix) {
  return name.rfind(prefix, 0) == 0 ? name.substr(prefix.size()) : name;
}

// Reads element i (in row-major order of the view) as double.
double ElementAsDouble(const TensorRecord& t, int64_t linear) {
  int64_t offset = t.storage_offset;
  for (size_t d = t.sizes.size(); d-- > 0;) {
    offset += (linear % t.sizes[d]) * t.strides[d];
    linear /= t.sizes[d];
  }
  const uint8_t* p = t.storage->data() + offset * ElementSize(t.dtype);
  switch (t.dtype) {
    case ScalarType::kFloat32: {
      float v;
      std::memcpy(&v, p, 4);
      return v;
    }
    case ScalarType::kInt64: {
      int64_t v;
      std::memcpy(&v, p, 8);
      return static_cast<double>(v);
    }
    default:
      ADD_FAILURE() << "unexpected dtype " << ScalarTypeName(t.dtype);
      return 0;
  }
}

// The bytes of a view, gathered in row-major order.
std::vector<uint8_t> ViewBytes(const TensorRecord& t) {
  const size_t es = ElementSize(t.dtype);
  std::vector<uint8_t> out;
  const int64_t n = t.numel();
  for (int64_t i = 0; i < n; ++i) {
    int64_t linear = i, offset = t.storage_offset;
    for (size_t d = t.sizes.size(); d-- > 0;) {
      offset += (linear % t.sizes[d]) * t.strides[d];
      linear /= t.sizes[d];
    }
    const uint8_t* p = t.storage->data() + offset * es;
    out.insert(out.end(), p, p + es);
  }
  return out;
}

void ExpectMatchesManifest(const NamedTensors& tensors, const std::string& manifest_path, int64_t expected_values) {
  const std::vector<ManifestEntry> manifest = ReadManifest(manifest_path);
  ASSERT_EQ(tensors.size(), manifest.size());
  int64_t values = 0;
  for (size_t i = 0; i < tensors.size(); ++i) {
    const auto& [name, t] = tensors[i];
    ASSERT_EQ(name.rfind("module.", 0), 0u) << name;
    EXPECT_EQ(StripPrefix(name, "module."), manifest[i].name) << "entry " << i;
    EXPECT_EQ(t.sizes, manifest[i].shape) << name;
    EXPECT_EQ(t.sizes.size(), t.strides.size());
    EXPECT_TRUE(t.is_contiguous()) << name;
    if (manifest[i].name.size() > 19 &&
        manifest[i].name.compare(manifest[i].name.size() - 19, 19, "num_batches_tracked") == 0) {
      EXPECT_EQ(t.dtype, ScalarType::kInt64) << name;
      EXPECT_TRUE(t.sizes.empty()) << name;
    } else {
      EXPECT_EQ(t.dtype, ScalarType::kFloat32) << name;
    }
    values += t.numel();
  }
  EXPECT_EQ(values, expected_values);
}

TEST(TorchArchive, ReadsMvsCheckpoint) {
  IGEV_SHARED_OR_SKIP(path, "fixtures/igev_mvs/weights.ckpt");
  IGEV_SHARED_OR_SKIP(manifest, "docs/igev_mvs_state_dict.txt");
  const NamedTensors tensors = ReadStateDict(path);
  ExpectMatchesManifest(tensors, manifest, 7296383);
  // Spot values: BatchNorm running_var is positive, num_batches_tracked a plain integer.
  for (const auto& [name, t] : tensors) {
    if (name.find("running_var") != std::string::npos) {
      for (int64_t i = 0; i < t.numel(); ++i) ASSERT_GT(ElementAsDouble(t, i), 0.0) << name;
    }
  }
}

TEST(TorchArchive, ReadsStereoCheckpoint) {
  IGEV_SHARED_OR_SKIP(path, "fixtures/igev_stereo/weights.pth");
  IGEV_SHARED_OR_SKIP(manifest, "docs/igev_stereo_state_dict.txt");
  const NamedTensors tensors = ReadStateDict(path);
  ExpectMatchesManifest(tensors, manifest, 12636463);
  // Both names of the aliased module are present (cnet's norm3 == downsample.1).
  int aliases = 0;
  for (const auto& [name, t] : tensors) {
    if (name.find("downsample.1.") != std::string::npos) ++aliases;
  }
  EXPECT_GT(aliases, 0);
}

// Parses "name (d0, d1, ...) dtype mean=M absmax=A" lines of the fixtures' .txt descriptions.
struct TensorDescription {
  std::string name;
  std::vector<int64_t> shape;
  std::string dtype;
  double mean = 0, absmax = 0;
};
std::vector<TensorDescription> ReadDescriptions(const std::string& path) {
  std::ifstream in(path);
  std::vector<TensorDescription> out;
  std::string line;
  while (std::getline(in, line)) {
    const size_t open = line.find(" (");
    const size_t close = line.find(") ");
    if (open == std::string::npos || close == std::string::npos || line.find("mean=") == std::string::npos) continue;
    TensorDescription d;
    d.name = line.substr(0, open);
    std::stringstream dims(line.substr(open + 2, close - open - 2));
    std::string tok;
    while (std::getline(dims, tok, ',')) {
      if (tok.find_first_of("0123456789") != std::string::npos) d.shape.push_back(std::stoll(tok));
    }
    std::stringstream rest(line.substr(close + 2));
    std::string mean, absmax;
    rest >> d.dtype >> mean >> absmax;
    d.mean = std::stod(mean.substr(5));
    d.absmax = std::stod(absmax.substr(7));
    out.push_back(d);
  }
  return out;
}

TEST(TorchArchive, ReadsFixtureTensorDict) {
  IGEV_SHARED_OR_SKIP(path, "fixtures/igev_mvs/case_b.pt");
  IGEV_SHARED_OR_SKIP(description, "fixtures/igev_mvs/case_b.txt");
  const NamedTensors tensors = ReadTensorDict(path);
  const std::vector<TensorDescription> expected = ReadDescriptions(description);
  ASSERT_EQ(expected.size(), 13u);
  ASSERT_EQ(tensors.size(), expected.size());
  for (size_t i = 0; i < tensors.size(); ++i) {
    const auto& [name, t] = tensors[i];
    EXPECT_EQ(name, expected[i].name);
    EXPECT_EQ(t.sizes, expected[i].shape) << name;
    EXPECT_EQ(ScalarTypeName(t.dtype), expected[i].dtype) << name;
    // The stated mean and max |x| pin the values, not only the layout.
    double sum = 0, absmax = 0;
    for (int64_t k = 0; k < t.numel(); ++k) {
      const double v = ElementAsDouble(t, k);
      sum += v;
      absmax = std::max(absmax, std::abs(v));
    }
    EXPECT_NEAR(sum / t.numel(), expected[i].mean, 1e-5 * std::max(1.0, std::abs(expected[i].mean))) << name;
    EXPECT_NEAR(absmax, expected[i].absmax, 1e-6 * std::max(1.0, expected[i].absmax)) << name;
  }
  // A plain dict is not hidden behind ReadStateDict's search either.
  EXPECT_EQ(ReadStateDict(path).size(), tensors.size());
}

std::shared_ptr<const std::vector<uint8_t>> RandomBytes(size_t n, std::mt19937& rng) {
  auto bytes = std::make_shared<std::vector<uint8_t>>(n);
  for (auto& b : *bytes) b = static_cast<uint8_t>(rng());
  return bytes;
}

TensorRecord Record(ScalarType dtype, std::vector<int64_t> sizes, std::vector<int64_t> strides, int64_t offset,
                    std::shared_ptr<const std::vector<uint8_t>> storage) {
  TensorRecord t;
  t.dtype = dtype;
  t.sizes = std::move(sizes);
  t.strides = std::move(strides);
  t.storage_offset = offset;
  t.storage = std::move(storage);
  return t;
}

// Every dtype, a 0-d tensor, an empty one, a strided view and two tensors sharing one storage.
NamedTensors SyntheticTensors() {
  std::mt19937 rng(7);
  NamedTensors tensors;
  tensors.emplace_back("module.conv.weight", Record(ScalarType::kFloat32, {4, 3, 3, 3}, {27, 9, 3, 1}, 0, RandomBytes(4 * 108, rng)));
  tensors.emplace_back("module.bn.num_batches_tracked", Record(ScalarType::kInt64, {}, {}, 0, RandomBytes(8, rng)));
  tensors.emplace_back("f64", Record(ScalarType::kFloat64, {5}, {1}, 0, RandomBytes(40, rng)));
  tensors.emplace_back("f16", Record(ScalarType::kFloat16, {2, 3}, {3, 1}, 0, RandomBytes(12, rng)));
  tensors.emplace_back("bf16", Record(ScalarType::kBFloat16, {3}, {1}, 0, RandomBytes(6, rng)));
  tensors.emplace_back("i32", Record(ScalarType::kInt32, {2}, {1}, 0, RandomBytes(8, rng)));
  tensors.emplace_back("i16", Record(ScalarType::kInt16, {2}, {1}, 0, RandomBytes(4, rng)));
  tensors.emplace_back("i8", Record(ScalarType::kInt8, {3}, {1}, 0, RandomBytes(3, rng)));
  tensors.emplace_back("u8", Record(ScalarType::kUInt8, {1, 1}, {1, 1}, 0, RandomBytes(1, rng)));
  auto bools = std::make_shared<std::vector<uint8_t>>(std::vector<uint8_t>{1, 0, 0, 1});
  tensors.emplace_back("b", Record(ScalarType::kBool, {4}, {1}, 0, bools));
  tensors.emplace_back("empty", Record(ScalarType::kFloat32, {0, 3}, {3, 1}, 0, RandomBytes(0, rng)));
  auto shared = RandomBytes(4 * 96, rng);
  tensors.emplace_back("shared.transposed", Record(ScalarType::kFloat32, {4, 8}, {1, 8}, 16, shared));
  tensors.emplace_back("shared.row", Record(ScalarType::kFloat32, {8}, {1}, 8, shared));
  return tensors;
}

void ExpectSameTensors(const NamedTensors& a, const NamedTensors& b) {
  ASSERT_EQ(a.size(), b.size());
  for (size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a[i].first, b[i].first);
    EXPECT_EQ(a[i].second.dtype, b[i].second.dtype) << a[i].first;
    EXPECT_EQ(a[i].second.sizes, b[i].second.sizes) << a[i].first;
    EXPECT_EQ(ViewBytes(a[i].second), ViewBytes(b[i].second)) << a[i].first;
  }
}

TEST(TorchArchive, RoundTripIsBitExact) {
  const NamedTensors tensors = SyntheticTensors();
  const std::string dir = testing::CreateTestDir("torch_archive");
  for (const std::string wrap : {"model", ""}) {
    const std::string path = JoinPath(dir, "rt_" + wrap + ".pth");
    WriteStateDict(path, tensors, wrap);
    const NamedTensors back = ReadStateDict(path);
    ExpectSameTensors(tensors, back);
    // Views and storage sharing survive: offsets and strides as written, one storage for both views.
    EXPECT_EQ(back[11].second.strides, (std::vector<int64_t>{1, 8}));
    EXPECT_EQ(back[11].second.storage_offset, 16);
    EXPECT_EQ(back[11].second.storage.get(), back[12].second.storage.get());
    EXPECT_EQ(back[11].second.storage_key, back[12].second.storage_key);
  }
  // The stream overloads produce and accept the same bytes.
  std::stringstream stream;
  WriteStateDict(stream, tensors);
  ExpectSameTensors(tensors, ReadStateDict(stream, "<stream>"));
  // Plain dicts (the fixtures' format) round-trip through ReadTensorDict.
  const std::string plain = JoinPath(dir, "plain.pt");
  WriteTensorDict(plain, tensors);
  ExpectSameTensors(tensors, ReadTensorDict(plain));
}

TEST(TorchArchive, InferenceDefaultsTravelBesideTheStateDict) {
  const NamedTensors tensors = SyntheticTensors();
  const std::string dir = testing::CreateTestDir("torch_archive_defaults");
  const std::string with = JoinPath(dir, "with.ckpt"), without = JoinPath(dir, "without.ckpt");
  WriteStateDict(with, tensors, "model", {{"input_scale", 2.0}, {"other", -0.125}});
  WriteStateDict(without, tensors, "model");
  ExpectSameTensors(tensors, ReadStateDict(with));  // the state dict is still found
  const InferenceDefaults defaults = ReadInferenceDefaults(with);
  ASSERT_EQ(defaults.size(), 2u);
  EXPECT_EQ(defaults[0].first, "input_scale");
  EXPECT_EQ(defaults[0].second, 2.0);
  EXPECT_EQ(defaults[1].second, -0.125);
  EXPECT_TRUE(ReadInferenceDefaults(without).empty());
  // Defaults need a {'model': ...} wrapper to sit beside.
  EXPECT_THROW(SerializeTensors(tensors, "", false, {{"input_scale", 2.0}}), Error);
}

TEST(TorchArchive, AuthorsCheckpointsCarryNoInferenceDefaults) {
  IGEV_SHARED_OR_SKIP(mvs, "fixtures/igev_mvs/weights.ckpt");
  IGEV_SHARED_OR_SKIP(stereo, "fixtures/igev_stereo/weights.pth");
  EXPECT_TRUE(ReadInferenceDefaults(mvs).empty());
  EXPECT_TRUE(ReadInferenceDefaults(stereo).empty());
}

TEST(TorchArchive, WrittenArchiveLayoutMatchesTorchSave) {
  const std::vector<uint8_t> bytes = SerializeTensors(SyntheticTensors(), "model", false);
  internal::ZipReader zip(bytes.data(), bytes.size(), "<memory>");
  ASSERT_GE(zip.entries().size(), 3u);
  EXPECT_EQ(zip.entries().front().name, "archive/data.pkl");
  EXPECT_EQ(zip.entries().back().name, "archive/version");
  EXPECT_EQ(zip.entries()[1].name, "archive/data/0");
  // 12 distinct storages (the two views share one).
  EXPECT_EQ(zip.entries().size(), 2u + 12u);
  for (size_t i = 0; i < zip.entries().size(); ++i) {
    const internal::ZipReader::Span span = zip.EntryData(static_cast<int>(i));
    EXPECT_EQ((span.data - bytes.data()) % 64, 0) << zip.entries()[i].name;
    EXPECT_EQ(zip.entries()[i].method, 0);
  }
  const internal::ZipReader::Span version = zip.EntryData(zip.Find("archive/version"));
  EXPECT_EQ(std::string(reinterpret_cast<const char*>(version.data), version.size), "3\n");
}

TEST(TorchArchive, RewritesFixtureCheckpointBitExactly) {
  IGEV_SHARED_OR_SKIP(path, "fixtures/igev_mvs/weights.ckpt");
  const NamedTensors original = ReadStateDict(path);
  const std::string out = JoinPath(testing::CreateTestDir("torch_archive"), "rewritten.ckpt");
  WriteStateDict(out, original, "model");
  ExpectSameTensors(original, ReadStateDict(out));
}

// --- Broken inputs -----------------------------------------------------------------------------

std::string WriteBytes(const std::string& name, const std::vector<uint8_t>& bytes) {
  static const std::string dir = testing::CreateTestDir("torch_archive_broken");
  const std::string path = JoinPath(dir, name);
  std::ofstream out(path, std::ios::binary);
  out.write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
  return path;
}

std::vector<uint8_t> Zip(const std::vector<std::pair<std::string, std::string>>& entries) {
  internal::ZipWriter zip;
  for (const auto& [name, data] : entries) zip.Add(name, data);
  return zip.Finish();
}

std::string Str(uint32_t n) {
  std::string s(4, '\0');
  for (int i = 0; i < 4; ++i) s[i] = static_cast<char>(n >> (8 * i));
  return s;
}
std::string Unicode(const std::string& s) { return "X" + Str(static_cast<uint32_t>(s.size())) + s; }

// {'a': tensor on a 4-element float storage with the given offset and size}, by hand.
std::string TensorPickle(int offset, int size, const std::string& rebuild = "_rebuild_tensor_v2") {
  return std::string("\x80\x02}(") + Unicode("a") + "ctorch._utils\n" + rebuild + "\n((" + Unicode("storage") +
         "ctorch\nFloatStorage\n" + Unicode("0") + Unicode("cpu") + "K\x04tQK" + static_cast<char>(offset) + "K" +
         static_cast<char>(size) + "\x85K\x01\x85\x89" + "ccollections\nOrderedDict\n)RtRu.";
}

TEST(TorchArchive, HandCraftedPickleIsRead) {
  const std::string storage(16, '\x01');
  const auto bytes = Zip({{"x/data.pkl", TensorPickle(1, 3)}, {"x/data/0", storage}});
  const NamedTensors t = ReadStateDict(bytes, "crafted");
  ASSERT_EQ(t.size(), 1u);
  EXPECT_EQ(t[0].first, "a");
  EXPECT_EQ(t[0].second.storage_offset, 1);
  EXPECT_EQ(t[0].second.sizes, std::vector<int64_t>{3});
}

TEST(TorchArchive, RejectsTruncatedFiles) {
  const std::vector<uint8_t> good = SerializeTensors(SyntheticTensors(), "model", false);
  ASSERT_NO_THROW(ReadStateDict(good, "good"));
  for (size_t cut : {size_t{0}, size_t{3}, size_t{30}, size_t{100}, good.size() / 3, good.size() / 2,
                     good.size() - 100, good.size() - 23, good.size() - 1}) {
    const std::vector<uint8_t> truncated(good.begin(), good.begin() + static_cast<std::ptrdiff_t>(cut));
    const std::string path = WriteBytes("truncated_" + std::to_string(cut) + ".pth", truncated);
    testing::ExpectDataErrorFrom([&] { ReadStateDict(path); }, path, "");
  }
  // Truncated through its central directory only: the message says so.
  const std::vector<uint8_t> tail_cut(good.begin(), good.end() - 1);
  testing::ExpectDataErrorFrom([&] { ReadStateDict(tail_cut, "cut"); }, "cut", "truncated");
}

TEST(TorchArchive, RejectsTruncatedFixture) {
  IGEV_SHARED_OR_SKIP(path, "fixtures/igev_mvs/case_b.pt");
  const std::vector<uint8_t> good = ReadFileBytes(path);
  for (size_t cut : {size_t{1}, size_t{64}, size_t{1117}, good.size() / 2, good.size() - 30}) {
    std::vector<uint8_t> truncated(good.begin(), good.begin() + static_cast<std::ptrdiff_t>(cut));
    const std::string out = WriteBytes("case_b_cut_" + std::to_string(cut) + ".pt", truncated);
    testing::ExpectDataErrorFrom([&] { ReadTensorDict(out); }, out, "");
  }
}

TEST(TorchArchive, RejectsNonZip) {
  const std::string text = "this is not a checkpoint\n";
  const std::string path = WriteBytes("not_a_zip.pth", std::vector<uint8_t>(text.begin(), text.end()));
  testing::ExpectDataErrorFrom([&] { ReadStateDict(path); }, path, "not a zip");
  const std::string empty = WriteBytes("empty.pth", {});
  testing::ExpectDataErrorFrom([&] { ReadStateDict(empty); }, empty, "not a zip");
  testing::ExpectDataErrorFrom([&] { ReadStateDict(JoinPath(testing::CreateTestDir("x"), "missing.pth")); }, "", "");
  std::vector<uint8_t> legacy = {0x80, 0x02, 0x8a, 0x0a, 0x6c, 0xfc, 0x9c, 0x46, 0xf9, 0x20, 0x6a, 0xa8, 0x50, 0x19, 0x2e};
  legacy.resize(64, 0);
  testing::ExpectDataErrorFrom([&] { ReadStateDict(legacy, "legacy.pth"); }, "legacy.pth", "legacy (pre-1.6) torch.save format");
  const auto no_pickle = Zip({{"a/version", "3\n"}});
  testing::ExpectDataErrorFrom([&] { ReadStateDict(no_pickle, "nopkl"); }, "nopkl", "data.pkl");
}

TEST(TorchArchive, RejectsUnsupportedOpcode) {
  // INST (protocol 0 class instantiation) is outside the supported set.
  const std::string pickle = std::string("\x80\x02}(") + Unicode("a") + "i__main__\nFoo\nu.";
  const std::string path = WriteBytes("inst.pth", Zip({{"w/data.pkl", pickle}}));
  testing::ExpectDataErrorFrom([&] { ReadStateDict(path); }, path, "unsupported pickle opcode INST (0x69)");
  testing::ExpectDataErrorFrom([&] { ReadStateDict(path); }, path, "w/data.pkl offset 10");
  const std::string unknown = std::string("\x80\x02\xff.");
  testing::ExpectDataErrorFrom([&] { ReadStateDict(Zip({{"w/data.pkl", unknown}}), "u"); }, "u", "unknown pickle opcode (0xff)");
  testing::ExpectDataErrorFrom([&] { ReadStateDict(Zip({{"w/data.pkl", "\x80\x02}"}}), "nostop"); }, "nostop", "without STOP");
  testing::ExpectDataErrorFrom([&] { ReadStateDict(Zip({{"w/data.pkl", "\x80\x02X\xff\xff\x00\x00ab."}}), "s"); }, "s",
                  "truncated pickle");
  testing::ExpectDataErrorFrom([&] { ReadStateDict(Zip({{"w/data.pkl", "\x80\x02h\x05."}}), "m"); }, "m", "memo 5 is unset");
  testing::ExpectDataErrorFrom([&] { ReadStateDict(Zip({{"w/data.pkl", "\x80\x02s."}}), "e"); }, "e", "empty stack");
}

TEST(TorchArchive, RejectsMissingOrMismatchedStorage) {
  const std::string storage(16, '\x01');
  const std::string missing = WriteBytes("missing_storage.pth", Zip({{"x/data.pkl", TensorPickle(0, 4)}}));
  testing::ExpectDataErrorFrom([&] { ReadStateDict(missing); }, missing, "no zip entry 'x/data/0'");
  const auto short_storage = Zip({{"x/data.pkl", TensorPickle(0, 4)}, {"x/data/0", storage.substr(0, 12)}});
  testing::ExpectDataErrorFrom([&] { ReadStateDict(short_storage, "short"); }, "short", "has 12 bytes");
  const auto out_of_bounds = Zip({{"x/data.pkl", TensorPickle(2, 3)}, {"x/data/0", storage}});
  testing::ExpectDataErrorFrom([&] { ReadStateDict(out_of_bounds, "oob"); }, "oob", "outside storage 0");
}

TEST(TorchArchive, RejectsCorruptAndCompressedEntries) {
  std::vector<uint8_t> bytes = SerializeTensors(SyntheticTensors(), "model", false);
  internal::ZipReader zip(bytes.data(), bytes.size(), "");
  const size_t data_offset = zip.EntryData(1).data - bytes.data();
  std::vector<uint8_t> flipped = bytes;
  flipped[data_offset] ^= 0x40;
  testing::ExpectDataErrorFrom([&] { ReadStateDict(flipped, "flip"); }, "flip", "CRC-32 mismatch");
  // Mark the first central-directory entry (data.pkl) as deflated.
  std::vector<uint8_t> deflated = bytes;
  const uint8_t cd_signature[] = {'P', 'K', 1, 2};
  auto it = std::search(deflated.begin(), deflated.end(), cd_signature, cd_signature + 4);
  ASSERT_NE(it, deflated.end());
  it[10] = 8;
  testing::ExpectDataErrorFrom([&] { ReadStateDict(deflated, "deflate"); }, "deflate", "compressed (method 8, deflate)");
}

TEST(TorchArchive, UnknownGlobalsFailOnlyWhereTensorsAreNeeded) {
  const std::string storage(16, '\x01');
  // A quantized tensor rebuild function is not supported: the error names it.
  const auto quantized = Zip({{"x/data.pkl", TensorPickle(0, 4, "_rebuild_qtensor")}, {"x/data/0", storage}});
  testing::ExpectDataErrorFrom([&] { ReadStateDict(quantized, "q"); }, "q", "torch._utils._rebuild_qtensor");
  testing::ExpectDataErrorFrom([&] { ReadTensorDict(quantized, "q"); }, "q", "torch._utils._rebuild_qtensor");
  // {'a': tensor, 'epoch': numpy scalar}: ReadTensorDict keeps the tensor and skips the scalar.
  std::string pickle = TensorPickle(0, 4);
  pickle.erase(pickle.size() - 2);  // drop SETITEMS STOP
  pickle += Unicode("epoch") + "cnumpy.core.multiarray\nscalar\n(" + Unicode("x") + "tR" + Unicode("n") + "Nu.";
  const auto mixed = Zip({{"x/data.pkl", pickle}, {"x/data/0", storage}});
  const NamedTensors t = ReadTensorDict(mixed, "mixed");
  ASSERT_EQ(t.size(), 1u);
  EXPECT_EQ(t[0].first, "a");
  testing::ExpectDataErrorFrom([&] { ReadStateDict(mixed, "mixed"); }, "mixed", "no state dict found");
}

// Random corruption of the pickle must end in a DataError or a valid result, never a crash or
// another exception type (run under AddressSanitizer too: ASAN_ENABLED=ON).
TEST(TorchArchive, SurvivesRandomlyCorruptedPickles) {
  const std::vector<uint8_t> good = SerializeTensors(SyntheticTensors(), "model", false);
  internal::ZipReader zip(good.data(), good.size(), "");
  std::vector<std::pair<std::string, std::string>> entries;
  for (size_t i = 0; i < zip.entries().size(); ++i) {
    const auto span = zip.EntryData(static_cast<int>(i));
    entries.emplace_back(zip.entries()[i].name, std::string(reinterpret_cast<const char*>(span.data), span.size));
  }
  std::mt19937 rng(123);
  int errors = 0;
  for (int trial = 0; trial < 3000; ++trial) {
    auto mutated = entries;
    std::string& pkl = mutated[0].second;
    const int edits = 1 + static_cast<int>(rng() % 4);
    for (int k = 0; k < edits; ++k) {
      const size_t at = rng() % pkl.size();
      switch (rng() % 3) {
        case 0: pkl[at] = static_cast<char>(rng()); break;
        case 1: pkl.erase(at, 1 + rng() % 8); break;
        default: pkl.resize(at); break;
      }
      if (pkl.empty()) pkl = ".";
    }
    try {
      ReadStateDict(Zip(mutated), "fuzz");
    } catch (const DataError&) {
      ++errors;
    }
  }
  EXPECT_GT(errors, 2000);
}

// The same for corruption anywhere in the archive (headers, directory, data).
TEST(TorchArchive, SurvivesRandomlyCorruptedArchives) {
  const std::vector<uint8_t> good = SerializeTensors(SyntheticTensors(), "model", false);
  std::mt19937 rng(321);
  int errors = 0;
  for (int trial = 0; trial < 3000; ++trial) {
    std::vector<uint8_t> bad = good;
    const int edits = 1 + static_cast<int>(rng() % 3);
    for (int k = 0; k < edits; ++k) {
      // Favour the central directory and end records, where the structure lives.
      const size_t at = (rng() % 2) ? rng() % bad.size() : bad.size() - 1 - rng() % std::min<size_t>(bad.size(), 800);
      bad[at] = static_cast<uint8_t>(rng());
    }
    try {
      ReadStateDict(bad, "fuzz");
    } catch (const DataError&) {
      ++errors;
    }
  }
  EXPECT_GT(errors, 1000);
}

// A zip entry can hide another entry (local header and data) inside its own data; nested this way a
// small file could name far more storage bytes than it holds. The reader refuses that.
TEST(TorchArchive, RejectsOverlappingStorageEntries) {
  auto u8_tensor = [](const std::string& key, int numel) {
    return Unicode("t" + key) + "ctorch._utils\n_rebuild_tensor_v2\n((" + Unicode("storage") +
           "ctorch\nByteStorage\n" + Unicode(key) + Unicode("cpu") + "J" + Str(numel) + "tQK" + std::string(1, '\0') +
           "J" + Str(numel) + "\x85K\x01\x85\x89" + "ccollections\nOrderedDict\n)RtR";
  };
  const std::string payload(4000, '\x07');
  const std::string inner_name = "x/data/1";
  auto u16 = [](uint16_t v) { return std::string{static_cast<char>(v), static_cast<char>(v >> 8)}; };
  const uint32_t crc = internal::Crc32(reinterpret_cast<const uint8_t*>(payload.data()), payload.size());
  const std::string inner = Str(0x04034b50) + u16(20) + u16(0) + u16(0) + u16(0) + u16(0x21) + Str(crc) +
                            Str(static_cast<uint32_t>(payload.size())) + Str(static_cast<uint32_t>(payload.size())) +
                            u16(static_cast<uint16_t>(inner_name.size())) + u16(0) + inner_name + payload;
  const std::string pickle = std::string("\x80\x02}(") + u8_tensor("0", static_cast<int>(inner.size())) +
                             u8_tensor("1", static_cast<int>(payload.size())) + "u.";
  std::vector<uint8_t> bytes = Zip({{"x/data.pkl", pickle}, {"x/data/0", inner}});
  internal::ZipReader zip(bytes.data(), bytes.size(), "");
  const uint32_t inner_offset = static_cast<uint32_t>(zip.EntryData(1).data - bytes.data());
  // Rebuild the directory with a third record pointing into x/data/0's data.
  const uint8_t* end = bytes.data() + bytes.size() - 22;
  uint32_t cd_offset, cd_size;
  std::memcpy(&cd_offset, end + 16, 4);
  std::memcpy(&cd_size, end + 12, 4);
  std::string cd(reinterpret_cast<const char*>(bytes.data()) + cd_offset, cd_size);
  cd += Str(0x02014b50) + u16(20) + u16(20) + u16(0) + u16(0) + u16(0) + u16(0x21) + Str(crc) +
        Str(static_cast<uint32_t>(payload.size())) + Str(static_cast<uint32_t>(payload.size())) +
        u16(static_cast<uint16_t>(inner_name.size())) + u16(0) + u16(0) + u16(0) + u16(0) + Str(0) +
        Str(inner_offset) + inner_name;
  bytes.resize(cd_offset);
  bytes.insert(bytes.end(), cd.begin(), cd.end());
  const std::string eocd = Str(0x06054b50) + u16(0) + u16(0) + u16(3) + u16(3) +
                           Str(static_cast<uint32_t>(cd.size())) + Str(cd_offset) + u16(0);
  bytes.insert(bytes.end(), eocd.begin(), eocd.end());
  testing::ExpectDataErrorFrom([&] { ReadStateDict(bytes, "overlap"); }, "overlap", "storage entries overlap");
}

}  // namespace
}  // namespace igev::ckpt
