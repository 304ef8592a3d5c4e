// bfloat16 autocast: the opt-in inference mode of both networks (IGEVMVSOptions.bf16,
// IGEVStereoOptions.bf16: CPU autocast switched on and off per stage by their forward()), and the
// training forward's region-wide autocast (TrainOptions.bf16, CPU or CUDA).
#pragma once

#include <ATen/autocast_mode.h>
#include <torch/torch.h>

namespace igev::core {

// bfloat16 results of the autocast stages back to float32 (a no-op on other dtypes, so the
// default path is untouched).
inline torch::Tensor F32(const torch::Tensor& x) {
  return x.scalar_type() == torch::kBFloat16 ? x.to(torch::kFloat32) : x;
}

// LibTorch CPU autocast to bfloat16. While it exists it holds autocast's cache of bfloat16 weight
// copies (one cast per weight and forward) and clears it at the end, unless an enclosing autocast
// region owns the cache. The previous autocast state is restored on destruction. Does nothing when
// constructed disabled.
class Bf16Autocast {
 public:
  explicit Bf16Autocast(bool enabled) : enabled_(enabled) {
    if (!enabled_) return;
    previous_enabled_ = at::autocast::is_cpu_enabled();
    previous_dtype_ = at::autocast::get_autocast_cpu_dtype();
    at::autocast::increment_nesting();
  }
  ~Bf16Autocast() {
    if (!enabled_) return;
    at::autocast::set_cpu_enabled(previous_enabled_);
    at::autocast::set_autocast_cpu_dtype(previous_dtype_);
    if (at::autocast::decrement_nesting() == 0) at::autocast::clear_cache();
  }
  Bf16Autocast(const Bf16Autocast&) = delete;
  Bf16Autocast& operator=(const Bf16Autocast&) = delete;
  void On() {
    if (!enabled_) return;
    at::autocast::set_autocast_cpu_dtype(at::kBFloat16);
    at::autocast::set_cpu_enabled(true);
  }
  void Off() {
    if (enabled_) at::autocast::set_cpu_enabled(false);
  }

 private:
  bool enabled_;
  bool previous_enabled_ = false;
  at::ScalarType previous_dtype_ = at::kBFloat16;
};

// bfloat16 autocast of the enclosed region on the device's autocast (CPU or CUDA) when enabled;
// the previous state comes back on destruction.
class AutocastScope {
 public:
  AutocastScope(bool enabled, const torch::Device& device) : enabled_(enabled), cuda_(device.is_cuda()) {
    if (!enabled_) return;
    if (cuda_) {
      previous_ = at::autocast::is_enabled();
      at::autocast::set_autocast_gpu_dtype(at::kBFloat16);
      at::autocast::set_enabled(true);
    } else {
      previous_ = at::autocast::is_cpu_enabled();
      at::autocast::set_autocast_cpu_dtype(at::kBFloat16);
      at::autocast::set_cpu_enabled(true);
    }
    at::autocast::increment_nesting();
  }
  ~AutocastScope() {
    if (!enabled_) return;
    if (at::autocast::decrement_nesting() == 0) at::autocast::clear_cache();
    if (cuda_) {
      at::autocast::set_enabled(previous_);
    } else {
      at::autocast::set_cpu_enabled(previous_);
    }
  }
  AutocastScope(const AutocastScope&) = delete;
  AutocastScope& operator=(const AutocastScope&) = delete;

 private:
  bool enabled_;
  bool cuda_;
  bool previous_ = false;
};

}  // namespace igev::core
