// A small, non-executing pickle virtual machine for torch.save's data.pkl (protocols 2 to 4).
//
// It builds an object graph of plain values (None, bool, int, float, str, bytes, tuple, list, dict,
// GLOBAL references) and recognises just what torch.save emits: collections.OrderedDict,
// torch._utils._rebuild_tensor_v2 / _rebuild_tensor / _rebuild_parameter(_with_state), and
// BINPERSID storages ('storage', torch.<X>Storage, key, location, numel). Calls of any other GLOBAL
// produce an opaque value that only fails when a tensor is required from it. Opcodes outside the
// supported set are rejected with their name and byte offset. Nothing is ever allocated from a size
// field that has not been checked against the bytes remaining, and all values live in an arena owned
// by the Unpickler (so cyclic or deeply nested graphs are freed without recursion).
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <unordered_map>
#include <utility>
#include <vector>

#include "io/checkpoint/torch_archive.h"

namespace igev::ckpt::internal {

enum class ValueKind { kNone, kBool, kInt, kFloat, kString, kBytes, kTuple, kList, kDict, kGlobal, kStorage, kTensor, kOpaque };
const char* ValueKindName(ValueKind kind);

struct Storage {
  ScalarType dtype = ScalarType::kFloat32;
  std::string key;
  int64_t numel = 0;
  std::shared_ptr<const std::vector<uint8_t>> bytes;
};

struct Value {
  ValueKind kind = ValueKind::kNone;
  int64_t int_value = 0;      // kInt, kBool (0/1)
  double float_value = 0.0;   // kFloat
  std::string text;           // kString, kBytes; kGlobal and kOpaque: "module.name" of the callable
  std::vector<Value*> items;  // kTuple, kList
  std::vector<std::pair<Value*, Value*>> dict;          // kDict, in insertion order
  std::unordered_map<std::string, size_t> dict_index;  // string keys -> index into dict
  std::shared_ptr<Storage> storage;                    // kStorage
  TensorRecord tensor;                                  // kTensor

  // Value of string key `key` in a dict, or nullptr.
  const Value* Get(const std::string& key) const;
  bool IsStringKeyedDict() const;
};

// Resolves a storage reference to its bytes; `numel` elements of `dtype` under `key`.
using StorageLoader =
    std::function<std::shared_ptr<const std::vector<uint8_t>>(const std::string& key, ScalarType dtype, int64_t numel)>;

class Unpickler {
 public:
  // `source` names the file in errors; `pickle_name` the entry (e.g. "weights/data.pkl").
  Unpickler(std::string source, std::string pickle_name, StorageLoader loader);

  // Runs the pickle to its STOP and returns the top-level value (owned by this Unpickler).
  const Value* Load(const uint8_t* data, size_t size);

 private:
  Value* New(ValueKind kind);
  Value* Call(Value* callable, Value* args, size_t op_offset);
  Value* PersistentLoad(Value* pid, size_t op_offset);
  Value* RebuildTensor(Value* args, size_t op_offset);

  std::string source_;
  std::string pickle_name_;
  StorageLoader loader_;
  std::vector<std::unique_ptr<Value>> arena_;
  std::unordered_map<std::string, std::shared_ptr<Storage>> storages_;
};

}  // namespace igev::ckpt::internal
