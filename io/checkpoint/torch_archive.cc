#include "io/checkpoint/torch_archive.h"

#include <algorithm>
#include <cstring>
#include <istream>
#include <iterator>
#include <limits>
#include <map>
#include <ostream>
#include <sstream>

#include "io/base/check.h"
#include "io/base/file_util.h"
#include "io/checkpoint/pickle_vm.h"
#include "io/checkpoint/zip_archive.h"

namespace igev::ckpt {
namespace {

using internal::Unpickler;
using internal::Value;
using internal::ValueKind;
using internal::ZipReader;

struct TypeInfo {
  ScalarType type;
  size_t size;
  const char* name;
  const char* storage;  // the torch.<X>Storage GLOBAL torch.save names
};
constexpr TypeInfo kTypes[] = {
    {ScalarType::kFloat32, 4, "float32", "FloatStorage"},   {ScalarType::kFloat64, 8, "float64", "DoubleStorage"},
    {ScalarType::kFloat16, 2, "float16", "HalfStorage"},    {ScalarType::kBFloat16, 2, "bfloat16", "BFloat16Storage"},
    {ScalarType::kInt64, 8, "int64", "LongStorage"},        {ScalarType::kInt32, 4, "int32", "IntStorage"},
    {ScalarType::kInt16, 2, "int16", "ShortStorage"},       {ScalarType::kInt8, 1, "int8", "CharStorage"},
    {ScalarType::kUInt8, 1, "uint8", "ByteStorage"},        {ScalarType::kBool, 1, "bool", "BoolStorage"},
};
const TypeInfo& Info(ScalarType type) {
  for (const TypeInfo& info : kTypes) {
    if (info.type == type) return info;
  }
  THROW_CHECK(false) << "unknown ScalarType " << static_cast<int>(type);
  return kTypes[0];
}

bool HostIsLittleEndian() {
  const uint16_t one = 1;
  uint8_t first;
  std::memcpy(&first, &one, 1);
  return first == 1;
}

// An opened archive: the zip directory plus the prefix ("weights/", "archive/", ...) of data.pkl.
struct Archive {
  ZipReader zip;
  std::string prefix;
  int pickle_index = -1;
  size_t zip_size = 0;
  mutable size_t copied_bytes = 0;

  Archive(const std::vector<uint8_t>& bytes, const std::string& source)
      : zip(bytes.data(), bytes.size(), source), zip_size(bytes.size()) {
    if (!HostIsLittleEndian()) THROW_DATA_ERROR(source) << "big-endian hosts are not supported";
    // torch.save names the folder after the file; take the data.pkl nearest the root.
    size_t best_depth = std::numeric_limits<size_t>::max();
    bool ambiguous = false;
    const std::string suffix = "data.pkl";
    for (size_t i = 0; i < zip.entries().size(); ++i) {
      const std::string& name = zip.entries()[i].name;
      if (name.size() < suffix.size() || name.compare(name.size() - suffix.size(), suffix.size(), suffix) != 0) continue;
      const std::string prefix_candidate = name.substr(0, name.size() - suffix.size());
      if (!prefix_candidate.empty() && prefix_candidate.back() != '/') continue;
      const size_t depth = static_cast<size_t>(std::count(name.begin(), name.end(), '/'));
      if (depth < best_depth) {
        best_depth = depth;
        pickle_index = static_cast<int>(i);
        prefix = prefix_candidate;
        ambiguous = false;
      } else if (depth == best_depth) {
        ambiguous = true;
      }
    }
    if (pickle_index < 0) {
      THROW_DATA_ERROR(source) << "zip archive without a data.pkl entry (not a torch.save file)";
    }
    if (ambiguous) THROW_DATA_ERROR(source) << "zip archive holds several data.pkl entries at the same depth";
  }

  const std::string& source() const { return zip.source(); }

  // Runs the pickle; storages are copied out of the archive as they are referenced.
  const Value* Load(Unpickler* unpickler) const {
    const ZipReader::Span pkl = zip.EntryData(pickle_index);
    return unpickler->Load(pkl.data, pkl.size);
  }

  internal::StorageLoader Loader() const {
    return [this](const std::string& key, ScalarType dtype, int64_t numel) {
      const std::string name = prefix + "data/" + key;
      const int index = zip.Find(name);
      if (index < 0) {
        THROW_DATA_ERROR(source()) << "storage '" << key << "' referenced by the pickle has no zip entry '" << name
                                   << "'";
      }
      const ZipReader::Span span = zip.EntryData(index);
      // Storages are copied out; overlapping entries could otherwise multiply the file's size.
      copied_bytes += span.size;
      if (copied_bytes > zip_size) {
        THROW_DATA_ERROR(source()) << "storage entries overlap (more storage bytes than the file holds)";
      }
      const size_t element_size = ElementSize(dtype);
      if (static_cast<uint64_t>(numel) > span.size / element_size || numel * element_size != span.size) {
        THROW_DATA_ERROR(source()) << "storage '" << key << "' should hold " << numel << " " << ScalarTypeName(dtype)
                                   << " elements, but zip entry '" << name << "' has " << span.size << " bytes";
      }
      return std::make_shared<const std::vector<uint8_t>>(span.data, span.data + span.size);
    };
  }
};

std::string DescribeValue(const Value* v) {
  std::string s = internal::ValueKindName(v->kind);
  if (v->kind == ValueKind::kOpaque || v->kind == ValueKind::kGlobal) s += " built by GLOBAL " + v->text;
  return s;
}

std::string DescribeKeys(const Value* dict) {
  std::ostringstream s;
  s << "[";
  for (size_t i = 0; i < dict->dict.size() && i < 8; ++i) {
    const Value* key = dict->dict[i].first;
    s << (i ? ", " : "") << (key->kind == ValueKind::kString ? "'" + key->text + "'" : DescribeValue(key));
  }
  if (dict->dict.size() > 8) s << ", ... (" << dict->dict.size() << " keys)";
  s << "]";
  return s.str();
}

bool IsTensorMap(const Value* v) {
  if (!v->IsStringKeyedDict()) return false;
  for (const auto& kv : v->dict) {
    if (kv.second->kind != ValueKind::kTensor) return false;
  }
  return true;
}

const Value* FindStateDict(const Value* v, int depth) {
  if (IsTensorMap(v)) return v;
  if (v->kind != ValueKind::kDict || depth >= 4) return nullptr;
  for (const char* key : {"model", "state_dict", "model_state_dict", "net"}) {
    if (const Value* child = v->Get(key)) {
      if (const Value* found = FindStateDict(child, depth + 1)) return found;
    }
  }
  return nullptr;
}

// Why `v` is not a state dict, for the error message.
std::string ExplainNotStateDict(const Value* v) {
  if (v->kind != ValueKind::kDict) return "the pickled object is a " + DescribeValue(v) + ", not a dict";
  for (const auto& kv : v->dict) {
    if (kv.second->kind == ValueKind::kOpaque && kv.second->text.rfind("torch", 0) == 0) {
      return "value of '" + kv.first->text + "' is built by the unsupported GLOBAL " + kv.second->text;
    }
  }
  return "no dict of name -> tensor at the top level or under 'model', 'state_dict', 'model_state_dict' or 'net'; "
         "top-level keys " + DescribeKeys(v);
}

NamedTensors Collect(const Value* dict) {
  NamedTensors result;
  result.reserve(dict->dict.size());
  for (const auto& kv : dict->dict) result.emplace_back(kv.first->text, kv.second->tensor);
  return result;
}

}  // namespace

size_t ElementSize(ScalarType type) { return Info(type).size; }
std::string ScalarTypeName(ScalarType type) { return Info(type).name; }

int64_t TensorRecord::numel() const {
  int64_t n = 1;
  for (int64_t s : sizes) n *= s;
  return n;
}

bool TensorRecord::is_contiguous() const {
  if (sizes.size() != strides.size()) return false;
  int64_t expected = 1;
  for (size_t d = sizes.size(); d-- > 0;) {
    if (sizes[d] == 0) return true;
    if (sizes[d] != 1 && strides[d] != expected) return false;
    expected *= sizes[d];
  }
  return true;
}

NamedTensors ReadStateDict(const std::vector<uint8_t>& file_bytes, const std::string& source) {
  Archive archive(file_bytes, source);
  Unpickler unpickler(source, archive.zip.entries()[archive.pickle_index].name, archive.Loader());
  const Value* root = archive.Load(&unpickler);
  const Value* state_dict = FindStateDict(root, 0);
  if (!state_dict) THROW_DATA_ERROR(source) << "no state dict found: " << ExplainNotStateDict(root);
  return Collect(state_dict);
}

NamedTensors ReadStateDict(std::istream& stream, const std::string& source) {
  std::vector<uint8_t> bytes((std::istreambuf_iterator<char>(stream)), std::istreambuf_iterator<char>());
  if (stream.bad()) THROW_DATA_ERROR(source) << "read error";
  return ReadStateDict(bytes, source);
}

NamedTensors ReadStateDict(const std::string& path) { return ReadStateDict(ReadFileBytes(path), path); }

NamedTensors ReadTensorDict(const std::vector<uint8_t>& file_bytes, const std::string& source) {
  Archive archive(file_bytes, source);
  Unpickler unpickler(source, archive.zip.entries()[archive.pickle_index].name, archive.Loader());
  const Value* root = archive.Load(&unpickler);
  if (!root->IsStringKeyedDict()) {
    THROW_DATA_ERROR(source) << "expected a dict of name -> tensor, found a " << DescribeValue(root);
  }
  NamedTensors result;
  for (const auto& [key, value] : root->dict) {
    if (value->kind == ValueKind::kTensor) {
      result.emplace_back(key->text, value->tensor);
    } else if (value->kind == ValueKind::kOpaque && value->text.rfind("torch", 0) == 0) {
      THROW_DATA_ERROR(source) << "value of '" << key->text << "' is built by the unsupported GLOBAL " << value->text;
    }
  }
  return result;
}

NamedTensors ReadTensorDict(const std::string& path) { return ReadTensorDict(ReadFileBytes(path), path); }

InferenceDefaults ReadInferenceDefaults(const std::vector<uint8_t>& file_bytes, const std::string& source) {
  Archive archive(file_bytes, source);
  Unpickler unpickler(source, archive.zip.entries()[archive.pickle_index].name, archive.Loader());
  const Value* root = archive.Load(&unpickler);
  InferenceDefaults defaults;
  if (root->kind != ValueKind::kDict) return defaults;
  const Value* entry = root->Get(kInferenceDefaultsKey);
  if (entry == nullptr) return defaults;
  if (!entry->IsStringKeyedDict()) {
    THROW_DATA_ERROR(source) << "'" << kInferenceDefaultsKey << "' is a " << DescribeValue(entry)
                             << ", expected a dict of str -> number";
  }
  for (const auto& [key, value] : entry->dict) {
    if (value->kind == ValueKind::kFloat) {
      defaults.emplace_back(key->text, value->float_value);
    } else if (value->kind == ValueKind::kInt) {
      defaults.emplace_back(key->text, static_cast<double>(value->int_value));
    } else {
      THROW_DATA_ERROR(source) << "'" << kInferenceDefaultsKey << "." << key->text << "' is a " << DescribeValue(value)
                               << ", expected a number";
    }
  }
  return defaults;
}

InferenceDefaults ReadInferenceDefaults(const std::string& path) {
  return ReadInferenceDefaults(ReadFileBytes(path), path);
}

double RecommendedInputScale(const std::string& path) {
  double scale = 1.0;
  for (const auto& [name, value] : ReadInferenceDefaults(path)) {
    if (name == "input_scale") scale = value;
  }
  if (!(scale > 0 && scale <= 4)) THROW_DATA_ERROR(path) << "recommended input_scale " << scale << " is not in (0, 4]";
  return scale;
}

}  // namespace igev::ckpt
