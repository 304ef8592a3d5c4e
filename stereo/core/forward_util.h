// What both networks' forward() needs besides the paper's steps: the memory layout of 2-D and 3-D
// tensors, the trace of named intermediates for parity tests, and per-stage wall/CPU timing. Kept
// here so that forward() reads as the method.
#pragma once

#include <torch/torch.h>

#include <map>
#include <string>
#include <vector>

#include "io/base/progress.h"
#include "stereo/core/autocast.h"

namespace igev::core {

// Named intermediates, keyed like the fixtures' forward hooks ("hook.<module>#<call>.out", ".in0",
// ".outJ", ".outJ.K").
using Trace = std::map<std::string, torch::Tensor>;

// Records into a trace when one is given; does nothing (and copies nothing) otherwise.
class Tracer {
 public:
  explicit Tracer(Trace* trace) : trace_(trace) {}
  bool enabled() const { return trace_ != nullptr; }
  void operator()(const std::string& name, const torch::Tensor& x) const {
    if (trace_ != nullptr) (*trace_)[name] = x.detach().contiguous().clone();
  }

 private:
  Trace* trace_;
};

// The memory formats a network runs its 2-D maps and 3-D volumes in (channels-last is oneDNN's
// fast path for 2-D convolutions on CPU).
struct TensorLayout {
  torch::MemoryFormat format_2d = torch::MemoryFormat::Contiguous;
  torch::MemoryFormat format_3d = torch::MemoryFormat::Contiguous;
  torch::Tensor operator()(const torch::Tensor& x) const { return x.contiguous(x.dim() == 5 ? format_3d : format_2d); }
};

// Wall-clock and process CPU seconds of consecutive stages. Disabled, it measures nothing and adds
// no synchronisation; enabled on CUDA, each lap synchronises the device first.
class StageClock {
 public:
  StageClock(bool enabled, const torch::Device& device);
  bool enabled() const { return enabled_; }
  // Adds the time since the previous lap (or construction) to *wall and *cpu.
  void AddLap(double* wall, double* cpu);
  // Appends it instead (per-iteration timings).
  void AppendLap(std::vector<double>* wall, std::vector<double>* cpu);
  // Since construction.
  double TotalWallSeconds() const { return total_.WallSeconds(); }
  double TotalCpuSeconds() const { return total_.CpuSeconds(); }

 private:
  void Lap(double* wall, double* cpu);
  bool enabled_, cuda_;
  WallCpuTimer total_, stage_;
};

// What every stage of a forward() uses: the device, the memory layout, the trace, the stage clock
// and bf16 autocast (CPU only: the 2-D convolution stages switch it on and off; what leaves them
// is cast to float32 with F32).
struct ForwardContext {
  ForwardContext(const torch::Device& d, const TensorLayout& l, Trace* t, bool timing, bool bf16)
      : device(d), layout(l), trace(t), clock(timing, d), autocast(bf16 && d.is_cpu()) {}
  torch::Device device;
  TensorLayout layout;
  Tracer trace;
  StageClock clock;
  Bf16Autocast autocast;
};

}  // namespace igev::core
