// WriteStateDict / WriteTensorDict: the pickle protocol 2 stream Python's pickler produces for
// torch.save(obj) of a (nested) state dict, and its zip container.
#include <algorithm>
#include <cstring>
#include <limits>
#include <map>
#include <ostream>

#include "io/base/check.h"
#include "io/base/file_util.h"
#include "io/checkpoint/torch_archive.h"
#include "io/checkpoint/zip_archive.h"

namespace igev::ckpt {
namespace {

const char* StorageGlobalName(ScalarType type) {
  switch (type) {
    case ScalarType::kFloat32: return "FloatStorage";
    case ScalarType::kFloat64: return "DoubleStorage";
    case ScalarType::kFloat16: return "HalfStorage";
    case ScalarType::kBFloat16: return "BFloat16Storage";
    case ScalarType::kInt64: return "LongStorage";
    case ScalarType::kInt32: return "IntStorage";
    case ScalarType::kInt16: return "ShortStorage";
    case ScalarType::kInt8: return "CharStorage";
    case ScalarType::kUInt8: return "ByteStorage";
    case ScalarType::kBool: return "BoolStorage";
  }
  return "FloatStorage";
}

// Emits opcodes the way CPython's protocol-2 pickler does for these objects, memoizing GLOBALs and
// repeated strings so the stream is as compact as torch.save's.
class Pickler {
 public:
  Pickler() { Op(0x80), Byte(2); }  // PROTO 2

  void Op(uint8_t op) { out_.push_back(static_cast<char>(op)); }
  void Byte(uint8_t b) { out_.push_back(static_cast<char>(b)); }
  void U32(uint32_t v) {
    for (int i = 0; i < 4; ++i) Byte(static_cast<uint8_t>(v >> (8 * i)));
  }

  void Put() {
    const uint32_t index = next_memo_++;
    if (index < 256) {
      Op('q'), Byte(static_cast<uint8_t>(index));
    } else {
      Op('r'), U32(index);
    }
  }
  void Get(uint32_t index) {
    if (index < 256) {
      Op('h'), Byte(static_cast<uint8_t>(index));
    } else {
      Op('j'), U32(index);
    }
  }
  // Memoized item: emits a BINGET if `memo_key` was seen, else runs `emit` and memoizes the result.
  template <typename F>
  void Memoized(const std::string& memo_key, F emit) {
    auto it = memo_.find(memo_key);
    if (it != memo_.end()) return Get(it->second);
    emit();
    memo_[memo_key] = next_memo_;
    Put();
  }

  void Global(const std::string& module, const std::string& name) {
    Memoized("g" + module + "\n" + name, [&] {
      Op('c');
      out_ += module + "\n" + name + "\n";
    });
  }
  void Unicode(const std::string& s, bool memoize) {
    auto emit = [&] {
      THROW_CHECK_LT(s.size(), 0xFFFFFFFFull);
      Op('X'), U32(static_cast<uint32_t>(s.size()));
      out_ += s;
    };
    if (memoize) {
      Memoized("s" + s, emit);
    } else {
      emit();
      Put();  // Python memoizes every str, even those used once
    }
  }
  void Int(int64_t v) {
    if (v >= 0 && v < 256) {
      Op('K'), Byte(static_cast<uint8_t>(v));
    } else if (v >= 0 && v < 65536) {
      Op('M'), Byte(static_cast<uint8_t>(v)), Byte(static_cast<uint8_t>(v >> 8));
    } else if (v >= std::numeric_limits<int32_t>::min() && v <= std::numeric_limits<int32_t>::max()) {
      Op('J'), U32(static_cast<uint32_t>(static_cast<int32_t>(v)));
    } else {  // LONG1, 8 bytes two's complement (Python would trim; any length is valid)
      Op(0x8a), Byte(8);
      for (int i = 0; i < 8; ++i) Byte(static_cast<uint8_t>(static_cast<uint64_t>(v) >> (8 * i)));
    }
  }
  void Float(double v) {  // BINFLOAT: big-endian IEEE double
    uint64_t bits = 0;
    std::memcpy(&bits, &v, sizeof(bits));
    Op('G');
    for (int i = 7; i >= 0; --i) Byte(static_cast<uint8_t>(bits >> (8 * i)));
  }
  void IntTuple(const std::vector<int64_t>& values) {
    if (values.empty()) return Op(')');
    if (values.size() > 3) Op('(');
    for (int64_t v : values) Int(v);
    if (values.size() > 3) {
      Op('t');
    } else {
      Op(static_cast<uint8_t>(0x84 + values.size()));  // TUPLE1..3
    }
    Put();
  }
  // collections.OrderedDict(): GLOBAL, EMPTY_TUPLE, REDUCE.
  void EmptyOrderedDict() {
    Global("collections", "OrderedDict");
    Op(')'), Op('R');
    Put();
  }

  std::string& out() { return out_; }

 private:
  std::string out_;
  uint32_t next_memo_ = 0;
  std::map<std::string, uint32_t> memo_;
};

// Checks a record before writing it: storage present, a whole number of elements, view in bounds.
void CheckRecord(const std::string& name, const TensorRecord& t) {
  THROW_CHECK(t.storage != nullptr) << "tensor '" << name << "' has no storage";
  const size_t element_size = ElementSize(t.dtype);
  THROW_CHECK_EQ(t.storage->size() % element_size, 0u) << "tensor '" << name << "': storage size";
  THROW_CHECK_EQ(t.sizes.size(), t.strides.size()) << "tensor '" << name << "'";
  const int64_t storage_numel = static_cast<int64_t>(t.storage->size() / element_size);
  int64_t last = t.storage_offset;
  bool empty = false;
  THROW_CHECK_GE(t.storage_offset, 0) << "tensor '" << name << "'";
  for (size_t d = 0; d < t.sizes.size(); ++d) {
    THROW_CHECK(t.sizes[d] >= 0 && t.strides[d] >= 0) << "tensor '" << name << "': negative size or stride";
    if (t.sizes[d] == 0) empty = true;
    last += (t.sizes[d] - 1) * t.strides[d];
  }
  THROW_CHECK(empty || last < storage_numel) << "tensor '" << name << "' lies outside its storage";
}

}  // namespace

std::vector<uint8_t> SerializeTensors(const NamedTensors& tensors, const std::string& wrap_key, bool plain_dict,
                                      const InferenceDefaults& defaults) {
  THROW_CHECK(defaults.empty() || (!wrap_key.empty() && !plain_dict))
      << "inference defaults need a wrapped state dict ({'model': ..., 'inference_defaults': ...})";
  // Storages are numbered in order of first use, shared ones once, as torch.save does.
  std::map<const std::vector<uint8_t>*, size_t> storage_keys;
  std::vector<const TensorRecord*> storages;
  for (const auto& [name, t] : tensors) {
    CheckRecord(name, t);
    if (storage_keys.emplace(t.storage.get(), storages.size()).second) storages.push_back(&t);
  }

  Pickler p;
  if (!wrap_key.empty()) {
    p.Op('}'), p.Put();  // EMPTY_DICT
    p.Unicode(wrap_key, true);
  }
  if (plain_dict) {
    p.Op('}'), p.Put();
  } else {
    p.EmptyOrderedDict();
  }
  // CPython batches SETITEMS by 1000; a single item is a bare SETITEM.
  constexpr size_t kBatch = 1000;
  for (size_t begin = 0; begin < tensors.size(); begin += kBatch) {
    const size_t end = std::min(tensors.size(), begin + kBatch);
    if (end - begin > 1) p.Op('(');
    for (size_t i = begin; i < end; ++i) {
      const auto& [name, t] = tensors[i];
      p.Unicode(name, false);
      p.Global("torch._utils", "_rebuild_tensor_v2");
      p.Op('(');
      // The persistent id ('storage', torch.XStorage, key, 'cpu', numel).
      p.Op('(');
      p.Unicode("storage", true);
      p.Global("torch", StorageGlobalName(t.dtype));
      p.Unicode(std::to_string(storage_keys.at(t.storage.get())), true);
      p.Unicode("cpu", true);
      p.Int(static_cast<int64_t>(t.storage->size() / ElementSize(t.dtype)));
      p.Op('t'), p.Put();
      p.Op('Q');  // BINPERSID
      p.Int(t.storage_offset);
      p.IntTuple(t.sizes);
      p.IntTuple(t.strides);
      p.Op(0x89);  // requires_grad = False
      p.EmptyOrderedDict();  // backward_hooks
      p.Op('t'), p.Put();
      p.Op('R'), p.Put();
    }
    p.Op(end - begin > 1 ? 'u' : 's');
  }
  if (!wrap_key.empty()) p.Op('s');
  if (!defaults.empty()) {
    p.Unicode(kInferenceDefaultsKey, true);
    p.Op('}'), p.Put();
    for (const auto& [key, value] : defaults) {
      p.Unicode(key, false);
      p.Float(value);
      p.Op('s');
    }
    p.Op('s');
  }
  p.Op('.');

  internal::ZipWriter zip;
  zip.Add("archive/data.pkl", p.out());
  for (size_t key = 0; key < storages.size(); ++key) {
    const std::vector<uint8_t>& bytes = *storages[key]->storage;
    zip.Add("archive/data/" + std::to_string(key), bytes.data(), bytes.size());
  }
  zip.Add("archive/version", "3\n");
  return zip.Finish();
}

void WriteStateDict(std::ostream& stream, const NamedTensors& tensors, const std::string& wrap_key,
                    const InferenceDefaults& defaults) {
  const std::vector<uint8_t> bytes = SerializeTensors(tensors, wrap_key, false, defaults);
  stream.write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
  THROW_CHECK(stream.good()) << "write failed";
}

void WriteStateDict(const std::string& path, const NamedTensors& tensors, const std::string& wrap_key,
                    const InferenceDefaults& defaults) {
  const std::vector<uint8_t> bytes = SerializeTensors(tensors, wrap_key, false, defaults);
  WriteFileAtomically(path, [&](std::ostream& os) {
    os.write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
  });
}

void WriteTensorDict(const std::string& path, const NamedTensors& tensors) {
  const std::vector<uint8_t> bytes = SerializeTensors(tensors, "", true);
  WriteFileAtomically(path, [&](std::ostream& os) {
    os.write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
  });
}

}  // namespace igev::ckpt
