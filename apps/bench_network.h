// What the two network benchmarks (igev_bench_mvs, igev_bench_stereo) share: their common flags,
// the device / thread / allocator set-up, the weight copy into the mode network, the synchronised
// CUDA timing loop and the rows of the mode comparison. Header-only, like bench_device.h.
#pragma once

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>
#include <torch/torch.h>

#include <iostream>
#include <string>
#include <vector>

#include "apps/bench_device.h"
#include "apps/bench_util.h"
#include "io/base/file_util.h"
#include "io/base/logging.h"
#include "io/base/progress.h"
#include "stereo/core/cpu_allocator.h"
#include "stereo/core/runtime.h"

namespace igev::apps {

struct NetworkBenchFlags {
  int repeats = 3, warmup = 1, threads = 0;
  std::string weights, json_path, case_path;
  bool reference = false, no_winograd = false, system_allocator = false;
  bool bf16 = false;
  double adaptive = 0.0;
  int adaptive_min = 4;
  std::string device_name = "cpu";
  bool no_tf32 = false, cudnn_benchmark = false;

  // --bf16 or --adaptive: the run compares that mode with the float32 full-iteration network.
  bool CompareMode() const { return bf16 || adaptive > 0; }
  std::string ModeName() const {
    return std::string(bf16 ? "bf16" : "fp32") + (adaptive > 0 ? " adaptive " + std::to_string(adaptive) : std::string());
  }
};

// The help texts that differ between the networks.
struct NetworkBenchHelp {
  std::string repeats, reference, system_allocator, case_file, bf16, adaptive;
};

inline void AddNetworkBenchFlags(CLI::App* app, const NetworkBenchHelp& help, NetworkBenchFlags* f) {
  app->add_option("--repeats", f->repeats, help.repeats)->check(CLI::Range(1, 100));
  app->add_option("--warmup", f->warmup, "Untimed runs per size first (oneDNN primitive creation)")->check(CLI::Range(0, 10));
  app->add_option("--threads", f->threads, "CPU threads (0: all cores)");
  app->add_option("--weights", f->weights, "Checkpoint to load (default: seeded random weights; speed is the same)");
  app->add_flag("--reference", f->reference, help.reference);
  app->add_flag("--no-winograd", f->no_winograd,
                "Direct convolutions in the update block (LibTorch's), not oneDNN's Winograd kernel");
  app->add_flag("--system-allocator", f->system_allocator, help.system_allocator);
  app->add_option("--json", f->json_path, "Also write the results as JSON here");
  app->add_option("--case", f->case_path, help.case_file);
  app->add_flag("--bf16", f->bf16, help.bf16);
  app->add_option("--adaptive", f->adaptive, help.adaptive)->check(CLI::NonNegativeNumber);
  app->add_option("--adaptive-min", f->adaptive_min, "--adaptive: iterations always run")->check(CLI::Range(1, 1000));
  app->add_option("--device", f->device_name,
                  "cpu, cuda or cuda:N (a CUDA LibTorch; synchronised timing, peak GPU memory)");
  app->add_flag("--no-tf32", f->no_tf32,
                "CUDA: no TF32 in cuDNN convolutions and cuBLAS matmuls (LibTorch's default allows it in cuDNN)");
  app->add_flag("--cudnn-benchmark", f->cudnn_benchmark,
                "CUDA: let cuDNN time its algorithms per shape (cudnn.benchmark)");
}

// CUDA numerics, threads and the CPU allocator; seeds LibTorch with 0 (the random weights and
// inputs). Returns the number of CPU threads.
inline int SetUpNetworkBench(const NetworkBenchFlags& f, const torch::Device& device) {
  if (device.is_cuda()) {
    if (f.no_tf32) {
      at::globalContext().setAllowTF32CuDNN(false);
      at::globalContext().setAllowTF32CuBLAS(false);
    }
    at::globalContext().setBenchmarkCuDNN(f.cudnn_benchmark);
  }
  const int num_threads = core::SetNumThreads(f.threads);
  if (!f.system_allocator) core::EnableCachingCpuAllocator();
  torch::manual_seed(0);
  return num_threads;
}

// Copies the parameters and buffers of `from` into `to` (same architecture), random ones too.
template <class Module>
void CopyWeights(Module& from, Module& to) {
  torch::NoGradGuard no_grad;
  const auto params = from->named_parameters(), buffers = from->named_buffers();
  for (auto& p : to->named_parameters()) p.value().copy_(params[p.key()]);
  for (auto& b : to->named_buffers()) b.value().copy_(buffers[b.key()]);
}

// CUDA: `repeats` calls of `forward`, each synchronised before and after, with `net`'s stage timers
// off; returns their times and sets *peak to the allocator's peaks over them.
template <class Net, class Forward>
std::vector<double> TimeSynchronised(Net& net, const torch::Device& device, int repeats, const std::string& label,
                                     Forward&& forward, GpuPeak* peak) {
  net->set_timing(false);
  Sync(device);
  ResetGpuPeak(device);
  std::vector<double> times;
  for (int r = 0; r < repeats; ++r) {
    Sync(device);
    Timer timer;
    forward();
    Sync(device);
    times.push_back(timer.ElapsedSeconds());
    LOG_INFO << label << " run " << r + 1 << "/" << repeats << ": " << times.back() << " s (synchronised)";
  }
  *peak = ReadGpuPeak(device);
  net->set_timing(true);
  return times;
}

// One row of the mode comparison (the network's difference figures are added by the caller).
inline nlohmann::json ModeComparisonRow(const NetworkBenchFlags& f, const std::string& input, int iterations,
                                        int iterations_run, int threads, const std::vector<double>& mode_times,
                                        const std::vector<double>& ref_times, const torch::Device& device,
                                        const GpuPeak& mode_peak, const GpuPeak& ref_peak) {
  nlohmann::json row = {{"input", input},
                        {"mode", f.ModeName()},
                        {"bf16", f.bf16},
                        {"adaptive_threshold", f.adaptive},
                        {"adaptive_min_iterations", f.adaptive_min},
                        {"iterations", iterations},
                        {"iterations_run", iterations_run},
                        {"threads", threads},
                        {"mode_s", Median(mode_times)},
                        {"mode_runs_s", mode_times},
                        {"fp32_s", Median(ref_times)},
                        {"fp32_runs_s", ref_times},
                        {"weights", f.weights.empty() ? "random" : f.weights}};
  LOG_INFO << input << " iters " << iterations << ": mode runs " << nlohmann::json(mode_times).dump()
           << " s, fp32 runs " << nlohmann::json(ref_times).dump() << " s";
  if (device.is_cuda()) {
    row["device"] = f.device_name;
    row["bf16_path"] = f.bf16 ? "cuda_autocast_whole_forward" : "none";
    row["mode_peak_gpu_allocated_mib"] = mode_peak.allocated_mib;
    row["mode_peak_gpu_reserved_mib"] = mode_peak.reserved_mib;
    row["fp32_peak_gpu_allocated_mib"] = ref_peak.allocated_mib;
    row["fp32_peak_gpu_reserved_mib"] = ref_peak.reserved_mib;
    row["cuda"] = CudaSettings();
    LOG_INFO << input << ": peak GPU memory allocated/reserved MiB: mode " << mode_peak.allocated_mib << "/"
             << mode_peak.reserved_mib << ", fp32 " << ref_peak.allocated_mib << "/" << ref_peak.reserved_mib;
  }
  return row;
}

// The CUDA fields of a main-table row: device, peaks, settings; whether the stage columns were
// synchronised with the GPU.
inline void AddGpuRowFields(nlohmann::json* row, const NetworkBenchFlags& f, const GpuPeak& peak,
                            bool stages_synchronised) {
  (*row)["device"] = f.device_name;
  (*row)["stage_times_synchronised"] = stages_synchronised;
  (*row)["peak_gpu_allocated_mib"] = peak.allocated_mib;
  (*row)["peak_gpu_reserved_mib"] = peak.reserved_mib;
  (*row)["cuda"] = CudaSettings();
}

// Prints the markdown table and writes the JSON rows when --json was given.
inline void PrintBenchResults(const std::string& table, const nlohmann::json& rows, const std::string& json_path) {
  std::cout << table << std::flush;
  if (!json_path.empty()) {
    WriteFileAtomically(json_path, [&](std::ostream& out) { out << rows.dump(2) << "\n"; }, /*binary=*/false);
  }
}

}  // namespace igev::apps
