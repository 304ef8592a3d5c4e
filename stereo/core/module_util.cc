#include "stereo/core/module_util.h"

namespace igev::core {
namespace {

void Collect(const torch::nn::Module& module, const std::string& prefix,
             std::vector<std::pair<std::string, torch::Tensor>>* out) {
  for (const auto& p : module.named_parameters(/*recurse=*/false)) out->emplace_back(prefix + p.key(), p.value());
  for (const auto& b : module.named_buffers(/*recurse=*/false)) out->emplace_back(prefix + b.key(), b.value());
  for (const auto& child : module.named_children()) Collect(*child.value(), prefix + child.key() + ".", out);
}

}  // namespace

std::vector<std::pair<std::string, torch::Tensor>> StateDictTensors(const torch::nn::Module& module) {
  std::vector<std::pair<std::string, torch::Tensor>> out;
  Collect(module, "", &out);
  return out;
}

int64_t CountParameters(const torch::nn::Module& module) {
  int64_t n = 0;
  for (const torch::Tensor& p : module.parameters()) n += p.numel();
  return n;
}

}  // namespace igev::core
