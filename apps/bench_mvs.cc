// bench_mvs: speed and memory of the IGEV-MVS network on synthetic inputs.
//
//   bench_mvs [--sizes 5x512x640,5x1152x1600] [--iters 32] [--repeats 3] [--warmup 1]
//             [--threads 0] [--weights W] [--reference] [--json out.json]
//             [--case case.pt]
//             [--bf16] [--adaptive T [--adaptive-min 4]]
//             [--device cpu|cuda|cuda:N [--no-tf32] [--cudnn-benchmark]]
//
// For every size (views × height × width): median wall time of the whole forward (test mode,
// inference mode, float32, batch 1) and of each stage (features, cost volume, regularisation,
// GRU iteration (median over the iterations of the median run), upsampling), and the peak resident
// memory of the process during the timed runs (VmHWM after resetting it through
// /proc/self/clear_refs). Process CPU seconds (all threads) are reported beside the wall times:
// on a machine shared with other jobs they show the work done, which wall time does not. --reference runs the paths that follow the Python ops one to one
// (NCHW, grid_sample warping of the whole volume, unfused GRU) to show what the speed-ups buy.
// The inputs are random images and a DTU-like rig (depth 425–935, 5 views on a 120-unit arc), or
// given inputs: --case reads a fixture file (imgs, proj_level_2, depth_min, depth_max as in
// ../shared/fixtures/igev_mvs/case_a.pt).
//
// Opt-in modes (--bf16, --adaptive T): the table then compares the mode with the float32
// full-iteration network on the same inputs and weights: median times of both, the iterations
// the mode ran, and max / mean |difference| of the final depth (scene units) and of the final
// index in depth samples (normalised index × (D − 1)). Random weights and random images make the
// convergence of --adaptive meaningless: use trained --weights and real views for that.
//
// --device cuda (a CUDA LibTorch; docs/gpu.md): the network and the inputs on the GPU. Every timed
// forward is bracketed by torch::cuda::synchronize(), so the median total is the GPU's time, not the
// time to queue its kernels; the timed runs run with the stage timers off, and one extra run with
// them on gives the stage columns, which are NOT synchronised on CUDA (IGEVMVS's stage laps do not
// wait for the GPU: treat them as launch order, not cost). Peak GPU memory is the CUDA caching
// allocator's peak of allocated and of reserved bytes over the timed runs (its cache emptied and
// its peaks reset before each size), read through c10/cuda when the build has IGEV_WITH_CUDA
// (apps/bench.cmake), else reported as -1. --bf16 on CUDA runs the mode network under CUDA
// autocast to bfloat16 for the whole forward (IGEVMVSOptions.bf16 is CPU autocast, per stage, and
// does nothing on CUDA); the authors' mixed_precision is autocast over almost the whole forward too.
// TF32: LibTorch's defaults (cuDNN convolutions may use TF32, cuBLAS matmuls not) unless --no-tf32.
#include <CLI/CLI.hpp>
#include <ATen/autocast_mode.h>
#include <nlohmann/json.hpp>
#include <torch/cuda.h>
#include <torch/torch.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "apps/app_util.h"
#include "apps/bench_device.h"
#include "apps/bench_util.h"
#include "io/base/check.h"
#include "io/base/file_util.h"
#include "io/base/logging.h"
#include "io/base/progress.h"
#include "mvs/igev_mvs.h"
#include "stereo/core/cpu_allocator.h"
#include "stereo/core/runtime.h"
#include "stereo/core/winograd_conv.h"
#include "stereo/core/state_dict.h"

namespace {

using namespace igev;
using apps::CudaBf16Autocast;
using apps::CudaSettings;
using apps::GpuPeak;
using apps::ReadGpuPeak;
using apps::ResetGpuPeak;
using apps::Sync;
using apps::Median;
using apps::ReadStatusMiB;
using apps::ResetPeakRss;

struct Size {
  int views, height, width;
};

std::vector<Size> ParseSizes(const std::string& text) {
  std::vector<Size> sizes;
  std::stringstream s(text);
  std::string item;
  while (std::getline(s, item, ',')) {
    Size size{0, 0, 0};
    char x1 = 0, x2 = 0;
    std::istringstream is(item);
    if (!(is >> size.views >> x1 >> size.height >> x2 >> size.width) || x1 != 'x' || x2 != 'x' || size.views < 2 ||
        size.height < 32 || size.width < 32) {
      throw Error("bad size '" + item + "' (expected VxHxW with V >= 2, H, W >= 32)");
    }
    sizes.push_back(size);
  }
  return sizes;
}

// Level-2 projections of a DTU-like rig: the reference at the origin looking down +z, the sources
// on an arc around it, all looking at the point (0, 0, 680).
torch::Tensor SyntheticProjections(int views, int height, int width) {
  const double f = 1.2 * width;
  torch::Tensor k = torch::eye(3, torch::kFloat64);
  k[0][0] = f;
  k[1][1] = f;
  k[0][2] = width / 2.0;
  k[1][2] = height / 2.0;
  std::vector<torch::Tensor> extrinsics;
  for (int v = 0; v < views; ++v) {
    const double angle = v == 0 ? 0.0 : 2.0 * M_PI * (v - 1) / std::max(1, views - 1);
    const double radius = v == 0 ? 0.0 : 120.0;
    const torch::Tensor centre = torch::tensor({radius * std::cos(angle), radius * std::sin(angle), 0.0}, torch::kFloat64);
    const torch::Tensor target = torch::tensor({0.0, 0.0, 680.0}, torch::kFloat64);
    const torch::Tensor z = (target - centre) / (target - centre).norm();
    torch::Tensor x = torch::cross(torch::tensor({0.0, 1.0, 0.0}, torch::kFloat64), z, 0);
    x = x / x.norm();
    const torch::Tensor y = torch::cross(z, x, 0);
    const torch::Tensor r = torch::stack({x, y, z});  // rows: camera axes in world coordinates
    torch::Tensor e = torch::eye(4, torch::kFloat64);
    e.narrow(0, 0, 3).narrow(1, 0, 3).copy_(r);
    e.narrow(0, 0, 3).select(1, 3).copy_(-torch::matmul(r, centre));
    extrinsics.push_back(e);
  }
  const torch::Tensor intrinsics = k.unsqueeze(0).expand({views, 3, 3}).unsqueeze(0);
  return mvs::QuarterResolutionProjection(intrinsics, torch::stack(extrinsics).unsqueeze(0));
}

// One benchmark input: (1,V,3,H,W) images in [-1, 1], level-2 projections, depth range.
struct Input {
  std::string name;
  torch::Tensor images, proj, depth_min, depth_max;
};

Input SyntheticInput(const Size& size) {
  Input in;
  in.name = std::to_string(size.views) + "x" + std::to_string(size.height) + "x" + std::to_string(size.width);
  in.images = torch::rand({1, size.views, 3, size.height, size.width}) * 2 - 1;
  in.proj = SyntheticProjections(size.views, size.height, size.width);
  in.depth_min = torch::tensor({425.f});
  in.depth_max = torch::tensor({935.f});
  return in;
}

Input CaseInput(const std::string& path) {
  const std::map<std::string, torch::Tensor> fx = core::LoadTensorFile(path);
  for (const char* key : {"imgs", "proj_level_2", "depth_min", "depth_max"}) {
    if (!fx.count(key)) THROW_DATA_ERROR(path) << "no tensor '" << key << "' (expected a fixture case file)";
  }
  Input in;
  in.images = fx.at("imgs").to(torch::kFloat32);
  if (in.images.dim() != 5 || in.images.size(0) != 1) THROW_DATA_ERROR(path) << "imgs must be (1,V,3,H,W), got " << in.images.sizes();
  in.proj = fx.at("proj_level_2");
  in.depth_min = fx.at("depth_min").reshape({1});
  in.depth_max = fx.at("depth_max").reshape({1});
  in.name = std::to_string(in.images.size(1)) + "x" + std::to_string(in.images.size(3)) + "x" +
            std::to_string(in.images.size(4)) + " (case)";
  return in;
}

Input OnDevice(const Input& in, const torch::Device& device) {
  if (device.is_cpu()) return in;
  Input out = in;
  out.images = in.images.to(device);
  out.proj = in.proj.to(device);
  out.depth_min = in.depth_min.to(device);
  out.depth_max = in.depth_max.to(device);
  return out;
}

// Median over `repeats` timed forwards of `net` (after `warmup` untimed ones); the last output.
// Logs the stage times (wall / process CPU seconds) of every run. On CUDA each timed forward is
// synchronised before and after (stage timers off), bf16 runs under CUDA autocast, and *gpu_peak
// receives the allocator's peaks over the timed runs.
mvs::IGEVMVSOutput TimeRuns(mvs::IGEVMVS& net, const Input& in, int warmup, int repeats, std::vector<double>* times,
                            const std::string& label, const torch::Device& device, bool cuda_bf16,
                            GpuPeak* gpu_peak) {
  CudaBf16Autocast autocast(cuda_bf16 && device.is_cuda());
  for (int i = 0; i < warmup; ++i) net->forward(in.images, in.proj, in.depth_min, in.depth_max);
  mvs::IGEVMVSOutput out;
  if (device.is_cuda()) {
    net->set_timing(false);
    Sync(device);
    ResetGpuPeak(device);
    for (int r = 0; r < repeats; ++r) {
      Sync(device);
      Timer timer;
      out = net->forward(in.images, in.proj, in.depth_min, in.depth_max);
      Sync(device);
      times->push_back(timer.ElapsedSeconds());
      LOG_INFO << label << " run " << r + 1 << ": total " << times->back() << " s (synchronised)";
    }
    *gpu_peak = ReadGpuPeak(device);
    net->set_timing(true);
    return out;
  }
  for (int r = 0; r < repeats; ++r) {
    out = net->forward(in.images, in.proj, in.depth_min, in.depth_max);
    const mvs::IGEVMVSTimings& t = net->timings();
    const mvs::IGEVMVSTimings& c = net->cpu_timings();
    times->push_back(t.total);
    LOG_INFO << label << " run " << r + 1 << ": total " << t.total << " s (CPU " << c.total << "), features "
             << t.features << " (" << c.features << "), cost volume " << t.cost_volume << " (" << c.cost_volume
             << "), regularisation " << t.regularisation << " (" << c.regularisation << "), GRU iteration median "
             << Median(t.iterations) << " (" << Median(c.iterations) << "), upsampling " << t.upsampling << " ("
             << c.upsampling << ")";
  }
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"IGEV-MVS benchmark: median time per stage and peak memory"};
  std::string sizes_text = "5x512x640,5x1152x1600";
  int iters = 32, repeats = 3, warmup = 1, threads = 0;
  std::string weights, json_path;
  bool reference = false, system_allocator = false;
  app.add_option("--sizes", sizes_text, "Comma-separated VxHxW inputs (views x height x width)");
  app.add_option("--iters", iters, "GRU iterations")->check(CLI::Range(1, 1000));
  app.add_option("--repeats", repeats, "Timed runs per size (median reported)")->check(CLI::Range(1, 100));
  app.add_option("--warmup", warmup, "Untimed runs per size first (oneDNN primitive creation)")->check(CLI::Range(0, 10));
  app.add_option("--threads", threads, "CPU threads (0: all cores)");
  app.add_option("--weights", weights, "Checkpoint to load (default: seeded random weights; speed is the same)");
  app.add_flag("--reference", reference, "Python-like paths: NCHW, grid_sample warping, unfused GRU");
  bool no_winograd = false;
  app.add_flag("--no-winograd", no_winograd, "Direct convolutions in the update block (LibTorch's), not oneDNN's Winograd kernel");
  app.add_flag("--system-allocator", system_allocator, "Keep LibTorch's default CPU allocator (no block caching)");
  app.add_option("--json", json_path, "Also write the results as JSON here");
  std::string case_path;
  int adaptive_min = 4;
  double adaptive = 0.0;
  bool bf16 = false;
  app.add_option("--case", case_path, "Inputs from a fixture case file (imgs, proj_level_2, depth_min, depth_max)");
  app.add_flag("--bf16", bf16, "Compare bfloat16 inference (IGEVMVSOptions.bf16) with float32");
  app.add_option("--adaptive", adaptive,
                 "Compare adaptive iterations (stop when the mean |update| < T depth samples) with the full count")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--adaptive-min", adaptive_min, "--adaptive: iterations always run")->check(CLI::Range(1, 1000));
  std::string device_name = "cpu";
  bool no_tf32 = false, cudnn_benchmark = false;
  app.add_option("--device", device_name, "cpu, cuda or cuda:N (a CUDA LibTorch; synchronised timing, peak GPU memory)");
  app.add_flag("--no-tf32", no_tf32, "CUDA: no TF32 in cuDNN convolutions and cuBLAS matmuls (LibTorch's default allows it in cuDNN)");
  app.add_flag("--cudnn-benchmark", cudnn_benchmark, "CUDA: let cuDNN time its algorithms per shape (cudnn.benchmark)");
  CLI11_PARSE(app, argc, argv);
  return igev::apps::RunReportingErrors("igev_bench_mvs", [&] {
    const std::vector<Size> sizes = ParseSizes(sizes_text);
    const torch::Device device(core::CheckDeviceName(device_name));
    const bool cuda = device.is_cuda();
    if (cuda) {
      if (no_tf32) {
        at::globalContext().setAllowTF32CuDNN(false);
        at::globalContext().setAllowTF32CuBLAS(false);
      }
      at::globalContext().setBenchmarkCuDNN(cudnn_benchmark);
    }
    const int num_threads = core::SetNumThreads(threads);
    nlohmann::json report = nlohmann::json::array();
    if (!system_allocator) core::EnableCachingCpuAllocator();
    torch::manual_seed(0);
    mvs::IGEVMVSOptions options;
    options.iterations = iters;
    if (no_winograd) options.winograd = false;
    if (reference) {
      options.channels_last = false;
      options.fused_gru = false;
      options.winograd = false;
      options.cost_volume = mvs::CostVolumeMode::kReference;
    }
    mvs::IGEVMVS net(options);
    if (!weights.empty()) core::LoadStateDictStrict(*net, core::LoadCheckpoint(weights, "module."), weights);
    net->eval();
    net->set_timing(true);
    // The mode's network (built outside InferenceMode: the fused GRU tracks parameter versions).
    mvs::IGEVMVS mode_net{nullptr};
    if (bf16 || adaptive > 0) {
      mvs::IGEVMVSOptions mode_options = options;
      mode_options.bf16 = bf16;
      mode_options.adaptive_threshold = adaptive;
      mode_options.adaptive_min_iterations = adaptive_min;
      mode_net = mvs::IGEVMVS(mode_options);
      {
        torch::NoGradGuard no_grad;
        const auto src = net->named_parameters(), src_b = net->named_buffers();
        for (auto& p : mode_net->named_parameters()) p.value().copy_(src[p.key()]);
        for (auto& b : mode_net->named_buffers()) b.value().copy_(src_b[b.key()]);
      }
    }
    if (cuda) {
      net->to(device);
      if (mode_net) mode_net->to(device);
    }
    torch::InferenceMode inference;
    // Built after the network so that the random images are those of earlier versions (same seed).
    std::vector<Input> inputs;
    if (!case_path.empty()) {
      inputs.push_back(CaseInput(case_path));
    } else {
      for (const Size& size : sizes) inputs.push_back(SyntheticInput(size));
    }
    if (bf16 || adaptive > 0) {
      // The mode's network: the same options and the same weights (copied: also random ones).
      mode_net->eval();
      mode_net->set_timing(true);
      const std::string mode = std::string(bf16 ? "bf16" : "fp32") +
                               (adaptive > 0 ? " adaptive " + std::to_string(adaptive) : std::string());
      LOG_INFO << "bench_mvs: " << (cuda ? device_name + " (" + CudaSettings().dump() + ")" : std::to_string(num_threads) + " threads")
               << ", mode '" << mode << "' against float32 with " << iters
               << " iterations, " << (weights.empty() ? "random weights" : "weights " + weights);
      std::ostringstream table;
      table << "| input | mode | iters run | mode s | fp32 s | speed-up | depth max | depth mean | index max (samples) | "
               "index mean (samples) |\n|---|---|---|---|---|---|---|---|---|---|\n";
      for (const Input& host_in : inputs) {
        const Input in = OnDevice(host_in, device);
        std::vector<double> mode_times, ref_times;
        GpuPeak mode_peak, ref_peak;
        const mvs::IGEVMVSOutput mode_out =
            TimeRuns(mode_net, in, warmup, repeats, &mode_times, mode, device, bf16, &mode_peak);
        const mvs::IGEVMVSOutput ref_out = TimeRuns(net, in, warmup, repeats, &ref_times, "fp32", device, false, &ref_peak);
        const torch::Tensor dd = (mode_out.depth - ref_out.depth).abs();
        const double samples = options.num_samples - 1;
        const torch::Tensor di = (mode_out.index - ref_out.index).abs() * samples;
        const double depth_max = dd.max().item<double>(), depth_mean = dd.mean().item<double>();
        const double index_max = di.max().item<double>(), index_mean = di.mean().item<double>();
        char line[512];
        std::snprintf(line, sizeof(line),
                      cuda ? "| %s | %s | %d/%d | %.4f | %.4f | %.2f | %.4g | %.4g | %.4g | %.4g |\n"
                           : "| %s | %s | %d/%d | %.2f | %.2f | %.2f | %.4g | %.4g | %.4g | %.4g |\n",
                      in.name.c_str(), mode.c_str(), mode_out.iterations_run, iters, Median(mode_times),
                      Median(ref_times), Median(ref_times) / Median(mode_times), depth_max, depth_mean, index_max,
                      index_mean);
        table << line;
        LOG_INFO << in.name << ": mode runs " << nlohmann::json(mode_times).dump() << " s, fp32 runs "
                 << nlohmann::json(ref_times).dump() << " s, last mean update " << mode_out.last_mean_update
                 << " samples";
        report.push_back({{"input", in.name},
                          {"mode", mode},
                          {"bf16", bf16},
                          {"adaptive_threshold", adaptive},
                          {"adaptive_min_iterations", adaptive_min},
                          {"iterations", iters},
                          {"iterations_run", mode_out.iterations_run},
                          {"threads", num_threads},
                          {"mode_s", Median(mode_times)},
                          {"mode_runs_s", mode_times},
                          {"fp32_s", Median(ref_times)},
                          {"fp32_runs_s", ref_times},
                          {"depth_max_abs_diff", depth_max},
                          {"depth_mean_abs_diff", depth_mean},
                          {"index_max_abs_diff_samples", index_max},
                          {"index_mean_abs_diff_samples", index_mean},
                          {"weights", weights.empty() ? "random" : weights}});
        if (cuda) {
          nlohmann::json& row = report.back();
          row["device"] = device_name;
          row["bf16_path"] = bf16 ? "cuda_autocast_whole_forward" : "none";
          row["mode_peak_gpu_allocated_mib"] = mode_peak.allocated_mib;
          row["mode_peak_gpu_reserved_mib"] = mode_peak.reserved_mib;
          row["fp32_peak_gpu_allocated_mib"] = ref_peak.allocated_mib;
          row["fp32_peak_gpu_reserved_mib"] = ref_peak.reserved_mib;
          row["cuda"] = CudaSettings();
          LOG_INFO << in.name << ": peak GPU memory allocated/reserved MiB: mode " << mode_peak.allocated_mib << "/"
                   << mode_peak.reserved_mib << ", fp32 " << ref_peak.allocated_mib << "/" << ref_peak.reserved_mib;
        }
      }
      std::cout << table.str() << std::flush;
      if (!json_path.empty()) {
        WriteFileAtomically(json_path, [&](std::ostream& out) { out << report.dump(2) << "\n"; }, /*binary=*/false);
      }
      return EXIT_SUCCESS;
    }
    LOG_INFO << "bench_mvs: " << num_threads << " threads, " << (reference ? "reference" : "optimised")
             << " paths, " << (system_allocator ? "system" : "caching") << " CPU allocator, oneDNN " << (at::hasMKLDNN() ? "available" : "absent");
    if (cuda) {
      LOG_INFO << "bench_mvs: on " << device_name << ", " << CudaSettings().dump();
    }
    std::ostringstream table;
    if (cuda) {
      table << "| views x H x W | iters | total s | features* | cost volume* | regularisation* | GRU iteration* | "
               "upsampling* | peak GPU allocated MiB | peak GPU reserved MiB | peak RSS MiB |\n"
               "|---|---|---|---|---|---|---|---|---|---|---|\n";
    } else {
      table << "| views x H x W | iters | total s | features | cost volume | regularisation | GRU iteration | "
               "upsampling | peak RSS MiB |\n|---|---|---|---|---|---|---|---|---|\n";
    }
    for (const Input& host_in : inputs) {
      const Input in = OnDevice(host_in, device);
      const torch::Tensor& images = in.images;
      const torch::Tensor& proj = in.proj;
      const torch::Tensor& depth_min = in.depth_min;
      const torch::Tensor& depth_max = in.depth_max;
      const Size size{static_cast<int>(images.size(1)), static_cast<int>(images.size(3)), static_cast<int>(images.size(4))};
      net->set_iterations(1);
      for (int i = 0; i < warmup; ++i) net->forward(images, proj, depth_min, depth_max);
      net->set_iterations(iters);
      ResetPeakRss();
      std::vector<double> total, features, cost, reg, iteration, upsample, cpu_total, cpu_features, cpu_cost, cpu_reg,
          cpu_iteration, cpu_upsample;
      GpuPeak gpu_peak;
      if (cuda) {
        // Timed runs: synchronised around each forward, stage timers off.
        net->set_timing(false);
        Sync(device);
        ResetGpuPeak(device);
        for (int r = 0; r < repeats; ++r) {
          Sync(device);
          Timer timer;
          net->forward(images, proj, depth_min, depth_max);
          Sync(device);
          total.push_back(timer.ElapsedSeconds());
          LOG_INFO << size.views << "x" << size.height << "x" << size.width << " run " << r + 1 << "/" << repeats
                   << ": " << total.back() << " s (synchronised)";
        }
        gpu_peak = ReadGpuPeak(device);
        net->set_timing(true);
      }
      // On CUDA one more run, with the stage timers on, for the (unsynchronised) stage columns.
      for (int r = 0; r < (cuda ? 1 : repeats); ++r) {
        net->forward(images, proj, depth_min, depth_max);
        if (cuda) Sync(device);
        const mvs::IGEVMVSTimings& t = net->timings();
        if (!cuda) total.push_back(t.total);
        features.push_back(t.features);
        cost.push_back(t.cost_volume);
        reg.push_back(t.regularisation);
        iteration.push_back(Median(t.iterations));
        upsample.push_back(t.upsampling);
        const mvs::IGEVMVSTimings& c = net->cpu_timings();
        cpu_total.push_back(c.total);
        cpu_features.push_back(c.features);
        cpu_cost.push_back(c.cost_volume);
        cpu_reg.push_back(c.regularisation);
        cpu_iteration.push_back(Median(c.iterations));
        cpu_upsample.push_back(c.upsampling);
        LOG_INFO << size.views << "x" << size.height << "x" << size.width << " run " << r + 1 << "/" << repeats
                 << ": " << t.total << " s wall, " << c.total << " s CPU" << (cuda ? " (stage timers on)" : "");
      }
      const double peak = ReadStatusMiB("VmHWM");
      char line[512];
      if (cuda) {
        std::snprintf(line, sizeof(line), "| %dx%dx%d | %d | %.4f | %.4f | %.4f | %.4f | %.5f | %.4f | %.0f | %.0f | %.0f |\n",
                      size.views, size.height, size.width, iters, Median(total), Median(features), Median(cost),
                      Median(reg), Median(iteration), Median(upsample), gpu_peak.allocated_mib, gpu_peak.reserved_mib,
                      peak);
        table << line;
        report.push_back({{"views", size.views},
                          {"height", size.height},
                          {"width", size.width},
                          {"iterations", iters},
                          {"repeats", repeats},
                          {"device", device_name},
                          {"reference_paths", reference},
                          {"total_s", Median(total)},
                          {"total_runs_s", total},
                          {"stage_times_synchronised", false},
                          {"features_s", Median(features)},
                          {"cost_volume_s", Median(cost)},
                          {"regularisation_s", Median(reg)},
                          {"gru_iteration_s", Median(iteration)},
                          {"upsampling_s", Median(upsample)},
                          {"peak_gpu_allocated_mib", gpu_peak.allocated_mib},
                          {"peak_gpu_reserved_mib", gpu_peak.reserved_mib},
                          {"peak_rss_mib", peak},
                          {"cuda", CudaSettings()}});
        continue;
      }
      std::snprintf(line, sizeof(line), "| %dx%dx%d | %d | %.2f | %.2f | %.2f | %.2f | %.3f | %.2f | %.0f |\n",
                    size.views, size.height, size.width, iters, Median(total), Median(features), Median(cost),
                    Median(reg), Median(iteration), Median(upsample), peak);
      table << line;
      std::snprintf(line, sizeof(line), "| (CPU s, all threads) | | %.2f | %.2f | %.2f | %.2f | %.3f | %.2f | |\n",
                    Median(cpu_total), Median(cpu_features), Median(cpu_cost), Median(cpu_reg), Median(cpu_iteration),
                    Median(cpu_upsample));
      table << line;
      report.push_back({{"views", size.views},
                        {"height", size.height},
                        {"width", size.width},
                        {"iterations", iters},
                        {"repeats", repeats},
                        {"threads", num_threads},
                        {"reference_paths", reference},
                        {"winograd", !reference && !no_winograd && core::WinogradAvailable()},
                        {"caching_allocator", !system_allocator},
                        {"total_s", Median(total)},
                        {"total_runs_s", total},
                        {"features_s", Median(features)},
                        {"cost_volume_s", Median(cost)},
                        {"regularisation_s", Median(reg)},
                        {"gru_iteration_s", Median(iteration)},
                        {"upsampling_s", Median(upsample)},
                        {"peak_rss_mib", peak},
                        {"cpu_s",
                         {{"total", Median(cpu_total)},
                          {"features", Median(cpu_features)},
                          {"cost_volume", Median(cpu_cost)},
                          {"regularisation", Median(cpu_reg)},
                          {"gru_iteration", Median(cpu_iteration)},
                          {"upsampling", Median(cpu_upsample)}}}});
    }
    if (cuda) {
      table << "\n* stage columns: one extra run with the stage timers on; IGEVMVS's stage laps do not synchronise "
               "with the GPU, so they show when each stage was queued, not what it cost. total s: median of "
               "synchronised forwards.\n";
    }
    std::cout << table.str() << std::flush;
    if (!json_path.empty()) {
      WriteFileAtomically(json_path, [&](std::ostream& out) { out << report.dump(2) << "\n"; }, /*binary=*/false);
    }
    return EXIT_SUCCESS;
  });
}
