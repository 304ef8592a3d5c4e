#include "stereo/core/state_dict.h"

#include <torch/torch.h>

#include <cstring>
#include <sstream>
#include <unordered_map>
#include <unordered_set>

#include "io/base/check.h"

namespace igev::core {
namespace {

torch::Dtype TorchDtype(ckpt::ScalarType type) {
  switch (type) {
    case ckpt::ScalarType::kFloat32: return torch::kFloat32;
    case ckpt::ScalarType::kFloat64: return torch::kFloat64;
    case ckpt::ScalarType::kFloat16: return torch::kFloat16;
    case ckpt::ScalarType::kBFloat16: return torch::kBFloat16;
    case ckpt::ScalarType::kInt64: return torch::kInt64;
    case ckpt::ScalarType::kInt32: return torch::kInt32;
    case ckpt::ScalarType::kInt16: return torch::kInt16;
    case ckpt::ScalarType::kInt8: return torch::kInt8;
    case ckpt::ScalarType::kUInt8: return torch::kUInt8;
    case ckpt::ScalarType::kBool: return torch::kBool;
  }
  THROW_CHECK(false) << "unknown checkpoint dtype";
  return torch::kFloat32;
}

ckpt::ScalarType CheckpointDtype(torch::Dtype type) {
  switch (type) {
    case torch::kFloat32: return ckpt::ScalarType::kFloat32;
    case torch::kFloat64: return ckpt::ScalarType::kFloat64;
    case torch::kFloat16: return ckpt::ScalarType::kFloat16;
    case torch::kBFloat16: return ckpt::ScalarType::kBFloat16;
    case torch::kInt64: return ckpt::ScalarType::kInt64;
    case torch::kInt32: return ckpt::ScalarType::kInt32;
    case torch::kInt16: return ckpt::ScalarType::kInt16;
    case torch::kInt8: return ckpt::ScalarType::kInt8;
    case torch::kUInt8: return ckpt::ScalarType::kUInt8;
    case torch::kBool: return ckpt::ScalarType::kBool;
    default: break;
  }
  THROW_CHECK(false) << "dtype " << type << " cannot be saved in a checkpoint";
  return ckpt::ScalarType::kFloat32;
}

std::string ShapeString(c10::IntArrayRef sizes) {
  std::ostringstream s;
  s << "[";
  for (size_t i = 0; i < sizes.size(); ++i) s << (i ? "," : "") << sizes[i];
  s << "]";
  return s.str();
}

void WalkStateDict(const torch::nn::Module& module, const std::string& prefix, NamedTorchTensors* out) {
  for (const auto& p : module.named_parameters(/*recurse=*/false)) {
    if (p.value().defined()) out->emplace_back(prefix + p.key(), p.value());
  }
  for (const auto& b : module.named_buffers(/*recurse=*/false)) {
    if (b.value().defined()) out->emplace_back(prefix + b.key(), b.value());
  }
  for (const auto& child : module.named_children()) WalkStateDict(*child.value(), prefix + child.key() + ".", out);
}

}  // namespace

torch::Tensor ToTorch(const ckpt::TensorRecord& record) {
  const torch::Dtype dtype = TorchDtype(record.dtype);
  THROW_CHECK_EQ(record.sizes.size(), record.strides.size());
  if (record.numel() == 0) return torch::empty(record.sizes, torch::TensorOptions().dtype(dtype));
  THROW_CHECK(record.storage != nullptr) << "tensor record without storage";
  const size_t element_size = ckpt::ElementSize(record.dtype);
  const int64_t storage_numel = static_cast<int64_t>(record.storage->size() / element_size);
  // Readers check views against their storage; hand-made records get the same check here.
  int64_t last = record.storage_offset;
  THROW_CHECK_GE(record.storage_offset, 0);
  for (size_t d = 0; d < record.sizes.size(); ++d) {
    THROW_CHECK(record.sizes[d] >= 0 && record.strides[d] >= 0);
    last += (record.sizes[d] - 1) * record.strides[d];
  }
  THROW_CHECK_LT(last, storage_numel) << "tensor view outside its storage";
  // from_blob never writes through the pointer here: the view is cloned at once.
  const torch::Tensor storage = torch::from_blob(const_cast<uint8_t*>(record.storage->data()), {storage_numel},
                                                 torch::TensorOptions().dtype(dtype));
  return storage.as_strided(record.sizes, record.strides, record.storage_offset)
      .clone(torch::MemoryFormat::Contiguous);
}

ckpt::TensorRecord FromTorch(const torch::Tensor& tensor) {
  THROW_CHECK(tensor.defined());
  const torch::Tensor t = tensor.detach().to(torch::kCPU).contiguous();
  ckpt::TensorRecord record;
  record.dtype = CheckpointDtype(t.scalar_type());
  record.sizes = t.sizes().vec();
  record.strides.assign(record.sizes.size(), 1);
  for (size_t d = record.sizes.size(); d-- > 1;) {
    record.strides[d - 1] = record.strides[d] * std::max<int64_t>(record.sizes[d], 1);
  }
  const size_t nbytes = static_cast<size_t>(t.numel()) * t.element_size();
  const auto* data = static_cast<const uint8_t*>(t.data_ptr());
  record.storage = std::make_shared<const std::vector<uint8_t>>(data, data + nbytes);
  return record;
}

NamedTorchTensors LoadCheckpoint(const std::string& path, const std::string& strip_prefix) {
  const ckpt::NamedTensors records = ckpt::ReadStateDict(path);
  NamedTorchTensors tensors;
  tensors.reserve(records.size());
  std::unordered_set<std::string> seen;
  for (const auto& [name, record] : records) {
    std::string key = name;
    if (!strip_prefix.empty() && key.rfind(strip_prefix, 0) == 0) key = key.substr(strip_prefix.size());
    if (!seen.insert(key).second) {
      throw DataError(path, "key '" + key + "' occurs twice after removing the prefix '" + strip_prefix + "'");
    }
    tensors.emplace_back(std::move(key), ToTorch(record));
  }
  return tensors;
}

std::map<std::string, torch::Tensor> LoadTensorFile(const std::string& path) {
  std::map<std::string, torch::Tensor> tensors;
  for (const auto& [name, record] : ckpt::ReadTensorDict(path)) tensors[name] = ToTorch(record);
  return tensors;
}

NamedTorchTensors ModuleStateDict(const torch::nn::Module& module) {
  NamedTorchTensors out;
  WalkStateDict(module, "", &out);
  return out;
}

std::string FormatManifest(const NamedTorchTensors& tensors) {
  std::ostringstream s;
  for (const auto& [name, t] : tensors) s << name << " " << ShapeString(t.sizes()) << "\n";
  return s.str();
}

std::string StateDictMismatch::Report() const {
  std::ostringstream s;
  for (const auto& k : missing) s << "  missing key: " << k << "\n";
  for (const auto& k : unexpected) s << "  unexpected key: " << k << "\n";
  for (const auto& k : shape_mismatches) s << "  shape mismatch: " << k << "\n";
  for (const auto& k : dtype_mismatches) s << "  dtype mismatch: " << k << "\n";
  return s.str();
}

StateDictMismatch CompareStateDict(const torch::nn::Module& module, const NamedTorchTensors& tensors) {
  const NamedTorchTensors expected = ModuleStateDict(module);
  std::unordered_map<std::string, const torch::Tensor*> given;
  StateDictMismatch result;
  for (const auto& [name, t] : tensors) {
    if (!given.emplace(name, &t).second) result.unexpected.push_back(name + " (given twice)");
  }
  std::unordered_set<std::string> known;
  for (const auto& [name, target] : expected) {
    known.insert(name);
    auto it = given.find(name);
    if (it == given.end()) {
      result.missing.push_back(name);
      continue;
    }
    const torch::Tensor& source = *it->second;
    if (!source.defined()) {
      result.shape_mismatches.push_back(name + ": expected " + ShapeString(target.sizes()) + " got an undefined tensor");
      continue;
    }
    if (source.sizes() != target.sizes()) {
      result.shape_mismatches.push_back(name + ": expected " + ShapeString(target.sizes()) + " got " +
                                        ShapeString(source.sizes()));
    }
    if (source.is_floating_point() != target.is_floating_point()) {
      result.dtype_mismatches.push_back(name + ": expected " + std::string(c10::toString(target.scalar_type())) +
                                        " got " + c10::toString(source.scalar_type()));
    }
  }
  for (const auto& [name, t] : tensors) {
    if (!known.count(name)) result.unexpected.push_back(name);
  }
  return result;
}

namespace {
// The module's parameters and buffers by state-dict name (they share storage with the module).
std::unordered_map<std::string, torch::Tensor> StateDictByName(const torch::nn::Module& module) {
  std::unordered_map<std::string, torch::Tensor> by_name;
  for (auto& [name, t] : ModuleStateDict(module)) by_name.emplace(name, t);
  return by_name;
}
}  // namespace

void LoadStateDictStrict(torch::nn::Module& module, const NamedTorchTensors& tensors, const std::string& source) {
  const StateDictMismatch mismatch = CompareStateDict(module, tensors);
  if (!mismatch.ok()) {
    std::ostringstream s;
    s << source << ": state dict does not match the module (" << mismatch.missing.size() << " missing, "
      << mismatch.unexpected.size() << " unexpected, " << mismatch.shape_mismatches.size() << " shape and "
      << mismatch.dtype_mismatches.size() << " dtype mismatches):\n"
      << mismatch.Report();
    throw Error(s.str());
  }
  const std::unordered_map<std::string, torch::Tensor> targets = StateDictByName(module);
  torch::NoGradGuard no_grad;
  for (const auto& [name, t] : tensors) targets.at(name).copy_(t);
}

std::vector<std::string> NotLoadedExactly(const torch::nn::Module& module, const NamedTorchTensors& tensors) {
  const std::unordered_map<std::string, torch::Tensor> targets = StateDictByName(module);
  std::vector<std::string> inexact;
  for (const auto& [name, t] : tensors) {
    const auto it = targets.find(name);
    if (it == targets.end()) continue;
    const torch::Tensor& target = it->second;
    if (!torch::equal(target.cpu(), t.to(target.scalar_type()))) inexact.push_back(name);
  }
  return inexact;
}

PartialLoad LoadStateDictMatching(torch::nn::Module& module, const NamedTorchTensors& tensors,
                                  const std::vector<std::string>& prefixes) {
  const std::unordered_map<std::string, torch::Tensor> targets = StateDictByName(module);
  const auto selected = [&](const std::string& name) {
    if (prefixes.empty()) return true;
    for (const auto& p : prefixes) {
      if (name.compare(0, p.size(), p) == 0) return true;
    }
    return false;
  };
  PartialLoad result;
  std::unordered_set<std::string> loaded;
  // An aliased module's tensor is loaded under either of its names (one storage), so "untouched"
  // goes by tensor, not by name.
  std::unordered_set<const void*> loaded_tensors;
  torch::NoGradGuard no_grad;
  for (const auto& [name, t] : tensors) {
    if (!selected(name)) continue;
    const auto it = targets.find(name);
    if (it == targets.end() || it->second.sizes() != t.sizes() ||
        it->second.is_floating_point() != t.is_floating_point() || !loaded.insert(name).second) {
      result.skipped.push_back(name);
      continue;
    }
    it->second.copy_(t);
    result.loaded.push_back(name);
    loaded_tensors.insert(it->second.unsafeGetTensorImpl());
  }
  for (const auto& [name, t] : ModuleStateDict(module)) {
    if (!loaded_tensors.count(t.unsafeGetTensorImpl())) result.untouched.push_back(name);
  }
  return result;
}

void SaveCheckpoint(const std::string& path, const torch::nn::Module& module, const std::string& prefix,
                    const std::string& wrap_key) {
  ckpt::NamedTensors records;
  // Aliased modules yield the same tensor under two names: save one storage for both, as torch.save does.
  std::unordered_map<const void*, ckpt::TensorRecord> by_impl;
  for (const auto& [name, t] : ModuleStateDict(module)) {
    const void* impl = t.unsafeGetTensorImpl();
    auto it = by_impl.find(impl);
    if (it == by_impl.end()) it = by_impl.emplace(impl, FromTorch(t)).first;
    records.emplace_back(prefix + name, it->second);
  }
  ckpt::WriteStateDict(path, records, wrap_key);
}

}  // namespace igev::core
