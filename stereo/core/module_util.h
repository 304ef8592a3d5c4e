// Small helpers over torch::nn::Module used by the networks and their tests.
#pragma once

#include <torch/torch.h>

#include <string>
#include <utility>
#include <vector>

namespace igev::core {

// The module's state in PyTorch state_dict() order: depth-first over modules in registration order,
// each module's own parameters, then its own buffers. Names are dotted paths ("cost_agg.conv1.0.bn.weight").
std::vector<std::pair<std::string, torch::Tensor>> StateDictTensors(const torch::nn::Module& module);

// Number of parameter elements (what PyTorch's sum(p.numel() for p in parameters()) gives).
int64_t CountParameters(const torch::nn::Module& module);

}  // namespace igev::core
