// The comparison of one training step with the authors' (../shared/fixtures/igev_*/train_step.pt),
// shared by mvs/training/train_step_test.cc and stereo/training/train_step_test.cc: the loss, the
// gradient norm before clipping, the clipped gradients by relative L2 error and cosine, and the
// BatchNorm running statistics after the step.
#pragma once

#include <gtest/gtest.h>
#include <torch/torch.h>

#include <algorithm>
#include <cstdlib>
#include <map>
#include <string>
#include <vector>

#include "io/checkpoint/torch_archive.h"
#include "stereo/core/state_dict.h"
#include "training/optimizer.h"

namespace igev::training::testing {

using TensorMap = std::map<std::string, torch::Tensor>;

inline torch::Tensor FindParameter(const NamedParameters& params, const std::string& name) {
  for (const auto& [n, p] : params) {
    if (n == name) return p;
  }
  return torch::Tensor();
}

inline torch::Tensor FindBuffer(torch::nn::Module& module, const std::string& name) {
  for (const auto& b : module.named_buffers(true)) {
    if (b.key() == name) return b.value();
  }
  return torch::Tensor();
}

struct Tolerances {
  double loss_rel = 2e-5;       // the loss
  double norm_rel = 1e-3;       // total gradient norm before clipping
  double grad_rel_l2 = 0.15;    // ||g - g_ref|| / ||g_ref|| per named gradient
  double grad_min_cos = 0.99;   // cosine(g, g_ref) per named gradient
  std::vector<std::string> tight;  // gradients held to tight_rel_l2
  double tight_rel_l2 = 0.02;
};

// Compares the step's results with the fixture; returns the number of gradients compared.
inline int CompareStep(const TensorMap& fx, torch::nn::Module& net, const NamedParameters& params, double loss, double norm,
                const Tolerances& tol) {
  const double ref_loss = fx.at("loss").item<double>();
  const double ref_norm = fx.at("grad_norm_before_clip").item<double>();
  EXPECT_NEAR(loss, ref_loss, tol.loss_rel * std::abs(ref_loss)) << "loss";
  EXPECT_NEAR(norm, ref_norm, tol.norm_rel * std::abs(ref_norm)) << "gradient norm before clipping";
  int compared = 0;
  if (const char* dump = std::getenv("IGEV_DUMP_GRADS")) {
    // Diagnostics: every clipped gradient of this step as a plain tensor dict.
    ckpt::NamedTensors records;
    for (const auto& [n, p] : params) {
      if (p.grad().defined()) records.emplace_back("grad." + n, core::FromTorch(p.grad()));
    }
    ckpt::WriteTensorDict(dump, records);
  }
  for (const auto& [key, expected] : fx) {
    if (key.rfind("grad.", 0) == 0) {
      const std::string name = key.substr(5);
      const torch::Tensor p = FindParameter(params, name);
      EXPECT_TRUE(p.defined()) << "no parameter " << name;
      if (!p.defined()) continue;
      EXPECT_TRUE(p.grad().defined()) << name << " has no gradient";
      if (!p.grad().defined()) continue;
      const torch::Tensor g = p.grad().to(torch::kFloat64);
      const torch::Tensor r = expected.to(torch::kFloat64);
      const double rel_l2 = ((g - r).norm() / r.norm()).item<double>();
      const double cos = ((g * r).sum() / (g.norm() * r.norm())).item<double>();
      const bool tight = std::find(tol.tight.begin(), tol.tight.end(), name) != tol.tight.end();
      EXPECT_LE(rel_l2, tight ? tol.tight_rel_l2 : tol.grad_rel_l2) << key << " (cosine " << cos << ")";
      EXPECT_GE(cos, tol.grad_min_cos) << key;
      ++compared;
    } else if (key.rfind("running_mean_after.", 0) == 0 || key.rfind("running_var_after.", 0) == 0) {
      const bool mean = key.rfind("running_mean_after.", 0) == 0;
      const std::string module = key.substr(key.find('.') + 1);
      const torch::Tensor b = FindBuffer(net, module + (mean ? ".running_mean" : ".running_var"));
      EXPECT_TRUE(b.defined()) << "no buffer for " << key;
      if (!b.defined()) continue;
      const double diff = (b - expected).abs().max().item<double>();
      EXPECT_LE(diff, 1e-5) << key << ": max |diff| " << diff;
    }
  }
  return compared;
}

}  // namespace igev::training::testing
