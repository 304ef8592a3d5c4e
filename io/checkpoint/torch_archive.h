// Reader (and writer) of PyTorch's torch.save files, standard library only (no LibTorch).
//
// Container: a zip archive, entries STORED, all under one folder "<prefix>/" (the name torch.save took
// from the file name, or "archive/"): "<prefix>/data.pkl" is the pickled object, "<prefix>/data/<key>"
// holds the raw little-endian bytes of storage <key>, "<prefix>/version" is "3\n".
// The pickle (protocol 2) builds tensors with REDUCE(torch._utils._rebuild_tensor_v2,
// (storage, offset, size, stride, requires_grad, backward_hooks)), where storage is BINPERSID of
// ('storage', <torch.XStorage GLOBAL>, key, location, numel). State dicts are
// collections.OrderedDict (LibTorch 1.13's pickle_load fails on those, hence this reader), possibly
// with a BUILD of {'_metadata': ...} after the items, and possibly nested ({'model': state_dict}).
// See ../shared/docs/checkpoint_format.md.
#pragma once

#include <cstdint>
#include <iosfwd>
#include <memory>
#include <string>
#include <utility>
#include <vector>

namespace igev::ckpt {

enum class ScalarType { kFloat32, kFloat64, kFloat16, kBFloat16, kInt64, kInt32, kInt16, kInt8, kUInt8, kBool };
size_t ElementSize(ScalarType type);
std::string ScalarTypeName(ScalarType type);

// A tensor as stored: a view (sizes, strides, offset in elements) into a shared storage of raw bytes.
struct TensorRecord {
  ScalarType dtype = ScalarType::kFloat32;
  std::vector<int64_t> sizes;
  std::vector<int64_t> strides;
  int64_t storage_offset = 0;
  std::string storage_key;
  std::shared_ptr<const std::vector<uint8_t>> storage;  // the whole storage, little-endian

  int64_t numel() const;
  // True if the view is the C-contiguous (row-major, dense) layout of its sizes.
  bool is_contiguous() const;
};

using NamedTensors = std::vector<std::pair<std::string, TensorRecord>>;

// Reads a checkpoint and returns its state dict in file order. The state dict is the top-level object
// if it maps names to tensors, else the first of 'model', 'state_dict', 'model_state_dict', 'net'
// that does (searched recursively). Throws igev::DataError naming the file on anything malformed:
// not a zip, truncated, missing data.pkl or storage, unsupported pickle opcode (named, with offset),
// unknown GLOBAL where a tensor is needed, tensor view out of its storage's bounds, storage size not
// matching its zip entry, CRC mismatch, compressed entry.
NamedTensors ReadStateDict(const std::string& path);
NamedTensors ReadStateDict(std::istream& stream, const std::string& source);
NamedTensors ReadStateDict(const std::vector<uint8_t>& file_bytes, const std::string& source);

// Reads every tensor of a plain dict file (the fixtures' .pt files: dict name -> tensor), in file
// order. Non-tensor values (ints, strings, ...) are skipped; a value built by an unsupported torch
// GLOBAL (sparse or quantized tensors, ...) is an error.
NamedTensors ReadTensorDict(const std::string& path);
NamedTensors ReadTensorDict(const std::vector<uint8_t>& file_bytes, const std::string& source);

// Numbers a checkpoint of this project may carry beside its state dict, such as the input scale
// its model is best run at: the top-level dict's entry "inference_defaults", a dict of
// str -> float ({'model': ..., 'inference_defaults': {'input_scale': 2.0}}). The authors' loaders
// read only 'model', so such a file still loads there.
using InferenceDefaults = std::vector<std::pair<std::string, double>>;
constexpr const char* kInferenceDefaultsKey = "inference_defaults";

// The inference defaults of a checkpoint, in file order; empty when it has none (every checkpoint
// of the authors'). Throws igev::DataError for a file that is not a checkpoint, or whose entry is
// not a dict of str -> number.
InferenceDefaults ReadInferenceDefaults(const std::string& path);
InferenceDefaults ReadInferenceDefaults(const std::vector<uint8_t>& file_bytes, const std::string& source);
// The input scale a checkpoint recommends for its network (entry "input_scale"; igev_stereo and
// igev_mvs apply it when the user gives no --scale), or 1 when it names none, as the authors'
// checkpoints do. Throws igev::DataError for a missing file, a non-checkpoint, or a scale outside
// (0, 4].
double RecommendedInputScale(const std::string& path);

// Writes `tensors` as torch.save does, in the authors' checkpoint format: if `wrap_key` is non-empty
// the file holds {wrap_key: OrderedDict(name -> tensor)}, else the OrderedDict itself. Names are
// written as given (add "module." yourself to match nn.DataParallel checkpoints). Records that share
// one storage object keep sharing it; views (offset, strides) are written as they are, after a bounds
// check. Archive layout: "archive/data.pkl", "archive/data/<i>", "archive/version" = "3\n", every
// entry STORED and 64-byte aligned. The path overload is atomic (temporary file, then rename).
// Python's torch.load reads the result. Non-empty `defaults` are written after the state dict under
// kInferenceDefaultsKey (needs a wrap_key).
void WriteStateDict(const std::string& path, const NamedTensors& tensors, const std::string& wrap_key = "model",
                    const InferenceDefaults& defaults = {});
void WriteStateDict(std::ostream& stream, const NamedTensors& tensors, const std::string& wrap_key = "model",
                    const InferenceDefaults& defaults = {});

// Writes a plain dict {name: tensor}, like the fixtures' .pt files (which LibTorch's torch::pickle_load
// also reads: useful to cross-check the writer against PyTorch's own reader).
void WriteTensorDict(const std::string& path, const NamedTensors& tensors);

// The archive bytes WriteStateDict / WriteTensorDict produce (plain_dict selects the latter).
std::vector<uint8_t> SerializeTensors(const NamedTensors& tensors, const std::string& wrap_key, bool plain_dict,
                                      const InferenceDefaults& defaults = {});

}  // namespace igev::ckpt
