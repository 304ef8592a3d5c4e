// Device helpers of the two network benchmarks (igev_bench, igev_bench_stereo): CUDA synchronisation,
// the caching allocator's peak memory, whole-forward CUDA bf16 autocast and the numerics settings for
// the report. Header-only, since IGEV_WITH_CUDA (c10/cuda statistics; apps/bench.cmake) is a
// per-target definition; everything also compiles against a CPU-only LibTorch.
#pragma once

#include <ATen/autocast_mode.h>
#include <nlohmann/json.hpp>
#include <torch/cuda.h>
#include <torch/torch.h>
#ifdef IGEV_WITH_CUDA
#include <c10/cuda/CUDACachingAllocator.h>
#endif

namespace igev::apps {

// Waits for the work queued on a CUDA device (nothing on CPU), so that clocks read around it time
// the work rather than its launch.
inline void Sync(const torch::Device& device) {
  if (device.is_cuda()) torch::cuda::synchronize(device.has_index() ? device.index() : -1);
}

// Peak GPU memory of the CUDA caching allocator in MiB; -1 where not measured.
struct GpuPeak {
  double allocated_mib = -1, reserved_mib = -1;
};

inline bool GpuStatsCompiled() {
#ifdef IGEV_WITH_CUDA
  return true;
#else
  return false;
#endif
}

// Empties the allocator's cache and resets its peaks (before a measurement).
inline void ResetGpuPeak(const torch::Device& device) {
#ifdef IGEV_WITH_CUDA
  if (!device.is_cuda()) return;
  c10::cuda::CUDACachingAllocator::emptyCache();
  c10::cuda::CUDACachingAllocator::resetPeakStats(device.has_index() ? device.index() : 0);
#else
  (void)device;
#endif
}

inline GpuPeak ReadGpuPeak(const torch::Device& device) {
  GpuPeak peak;
#ifdef IGEV_WITH_CUDA
  if (!device.is_cuda()) return peak;
  const auto stats = c10::cuda::CUDACachingAllocator::getDeviceStats(device.has_index() ? device.index() : 0);
  // Index 0 of each StatArray is StatType::AGGREGATE (all pools).
  peak.allocated_mib = static_cast<double>(stats.allocated_bytes[0].peak) / (1 << 20);
  peak.reserved_mib = static_cast<double>(stats.reserved_bytes[0].peak) / (1 << 20);
#else
  (void)device;
#endif
  return peak;
}

// CUDA autocast to bfloat16 while it exists (does nothing when constructed disabled); restores the
// previous state and clears autocast's weight-cast cache at the end.
class CudaBf16Autocast {
 public:
  explicit CudaBf16Autocast(bool enabled) : enabled_(enabled) {
    if (!enabled_) return;
#if TORCH_VERSION_MAJOR > 2 || (TORCH_VERSION_MAJOR == 2 && TORCH_VERSION_MINOR >= 4)
    previous_enabled_ = at::autocast::is_autocast_enabled(at::kCUDA);
    previous_dtype_ = at::autocast::get_autocast_dtype(at::kCUDA);
    at::autocast::set_autocast_dtype(at::kCUDA, at::kBFloat16);
    at::autocast::set_autocast_enabled(at::kCUDA, true);
#else
    previous_enabled_ = at::autocast::is_enabled();
    previous_dtype_ = at::autocast::get_autocast_gpu_dtype();
    at::autocast::set_autocast_gpu_dtype(at::kBFloat16);
    at::autocast::set_enabled(true);
#endif
    at::autocast::increment_nesting();
  }
  ~CudaBf16Autocast() {
    if (!enabled_) return;
#if TORCH_VERSION_MAJOR > 2 || (TORCH_VERSION_MAJOR == 2 && TORCH_VERSION_MINOR >= 4)
    at::autocast::set_autocast_enabled(at::kCUDA, previous_enabled_);
    at::autocast::set_autocast_dtype(at::kCUDA, previous_dtype_);
#else
    at::autocast::set_enabled(previous_enabled_);
    at::autocast::set_autocast_gpu_dtype(previous_dtype_);
#endif
    if (at::autocast::decrement_nesting() == 0) at::autocast::clear_cache();
  }
  CudaBf16Autocast(const CudaBf16Autocast&) = delete;
  CudaBf16Autocast& operator=(const CudaBf16Autocast&) = delete;

 private:
  bool enabled_;
  bool previous_enabled_ = false;
  at::ScalarType previous_dtype_ = at::kHalf;
};

// The CUDA numerics settings in force, for the report.
inline nlohmann::json CudaSettings() {
  auto& ctx = at::globalContext();
  return {{"tf32_cudnn", ctx.allowTF32CuDNN()},
          {"tf32_cublas", ctx.allowTF32CuBLAS()},
          {"cudnn_benchmark", ctx.benchmarkCuDNN()},
          {"cudnn_deterministic", ctx.deterministicCuDNN()},
          {"torch_version", TORCH_VERSION},
          {"gpu_memory_stats", GpuStatsCompiled()}};
}

}  // namespace igev::apps
