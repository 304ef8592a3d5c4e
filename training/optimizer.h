// AdamW exactly as torch.optim.AdamW (PyTorch 1.13, single-tensor path, amsgrad=False), over named
// parameters so that its state can be saved with names and restored into a fresh model:
//   p <- p (1 - lr wd); m <- b1 m + (1 - b1) g; v <- b2 v + (1 - b2) g^2;
//   p <- p - lr / (1 - b1^t) * m / (sqrt(v) / sqrt(1 - b2^t) + eps).
// Parameters whose gradient is undefined are skipped entirely (no decay, no step count), as
// PyTorch skips p.grad is None. Also the gradient-norm clipping of torch.nn.utils.clip_grad_norm_.
#pragma once

#include <torch/torch.h>

#include <string>
#include <utility>
#include <vector>

namespace igev::training {

using NamedParameters = std::vector<std::pair<std::string, torch::Tensor>>;

// The module's trainable parameters with their state_dict names, each tensor once (aliased
// submodules, e.g. IGEV-Stereo's cnet norm3 = downsample.1, keep their first name), in
// registration order.
NamedParameters UniqueNamedParameters(const torch::nn::Module& module);

struct AdamWOptions {
  double lr = 2e-4;            // train_*.py --lr 0.0002 (the schedule overrides it per step)
  double beta1 = 0.9;
  double beta2 = 0.999;
  double eps = 1e-8;           // train_*.py: eps=1e-8
  double weight_decay = 1e-5;  // train_*.py: weight_decay=.00001
};

class AdamW {
 public:
  AdamW(NamedParameters parameters, const AdamWOptions& options);

  void set_lr(double lr) { options_.lr = lr; }
  double lr() const { return options_.lr; }
  void ZeroGrad();
  void Step();

  // State as named tensors: "<name>.exp_avg", "<name>.exp_avg_sq", "<name>.step" (float32 0-d, as
  // PyTorch 1.13 keeps it), for parameters that have taken a step.
  std::vector<std::pair<std::string, torch::Tensor>> StateTensors() const;
  // Restores StateTensors(); throws igev::Error naming `source` on unknown names or shape mismatches.
  void LoadStateTensors(const std::vector<std::pair<std::string, torch::Tensor>>& state, const std::string& source);

  const NamedParameters& parameters() const { return parameters_; }

 private:
  struct State {
    torch::Tensor exp_avg, exp_avg_sq;
    int64_t step = 0;
  };
  NamedParameters parameters_;
  std::vector<State> state_;
  AdamWOptions options_;
};

// torch.nn.utils.clip_grad_norm_(parameters, max_norm): total 2-norm of all defined gradients,
// scaled by min(1, max_norm / (norm + 1e-6)). Returns the norm before clipping.
double ClipGradNorm(const NamedParameters& parameters, double max_norm);

}  // namespace igev::training
