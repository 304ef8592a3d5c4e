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
#include "apps/bench_network.h"
#include "io/base/check.h"
#include "mvs/igev_mvs.h"
#include "stereo/core/runtime.h"
#include "stereo/core/state_dict.h"
#include "stereo/core/winograd_conv.h"

namespace {

using namespace igev;
using namespace igev::apps;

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
mvs::IGEVMVSOutput TimeRuns(mvs::IGEVMVS& net, const Input& in, const NetworkBenchFlags& f, std::vector<double>* times,
                            const std::string& label, const torch::Device& device, bool cuda_bf16,
                            GpuPeak* gpu_peak) {
  CudaBf16Autocast autocast(cuda_bf16 && device.is_cuda());
  const auto forward = [&] { return net->forward(in.images, in.proj, in.depth_min, in.depth_max); };
  for (int i = 0; i < f.warmup; ++i) forward();
  mvs::IGEVMVSOutput out;
  if (device.is_cuda()) {
    *times = TimeSynchronised(net, device, f.repeats, label, [&] { out = forward(); }, gpu_peak);
    return out;
  }
  for (int r = 0; r < f.repeats; ++r) {
    out = forward();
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

// --bf16 / --adaptive: the mode network against the float32 one on every input.
void CompareMode(const NetworkBenchFlags& f, mvs::IGEVMVS& net, mvs::IGEVMVS& mode_net, const std::vector<Input>& inputs,
                 const torch::Device& device, int num_threads, int iters, int num_samples) {
  mode_net->eval();
  mode_net->set_timing(true);
  const std::string mode = f.ModeName();
  LOG_INFO << "bench_mvs: "
           << (device.is_cuda() ? f.device_name + " (" + CudaSettings().dump() + ")" : std::to_string(num_threads) + " threads")
           << ", mode '" << mode << "' against float32 with " << iters << " iterations, "
           << (f.weights.empty() ? "random weights" : "weights " + f.weights);
  std::ostringstream table;
  table << "| input | mode | iters run | mode s | fp32 s | speed-up | depth max | depth mean | index max (samples) | "
           "index mean (samples) |\n|---|---|---|---|---|---|---|---|---|---|\n";
  nlohmann::json report = nlohmann::json::array();
  for (const Input& host_in : inputs) {
    const Input in = OnDevice(host_in, device);
    std::vector<double> mode_times, ref_times;
    GpuPeak mode_peak, ref_peak;
    const mvs::IGEVMVSOutput mode_out = TimeRuns(mode_net, in, f, &mode_times, mode, device, f.bf16, &mode_peak);
    const mvs::IGEVMVSOutput ref_out = TimeRuns(net, in, f, &ref_times, "fp32", device, false, &ref_peak);
    const torch::Tensor dd = (mode_out.depth - ref_out.depth).abs();
    const torch::Tensor di = (mode_out.index - ref_out.index).abs() * static_cast<double>(num_samples - 1);
    const double depth_max = dd.max().item<double>(), depth_mean = dd.mean().item<double>();
    const double index_max = di.max().item<double>(), index_mean = di.mean().item<double>();
    char line[512];
    std::snprintf(line, sizeof(line),
                  device.is_cuda() ? "| %s | %s | %d/%d | %.4f | %.4f | %.2f | %.4g | %.4g | %.4g | %.4g |\n"
                                   : "| %s | %s | %d/%d | %.2f | %.2f | %.2f | %.4g | %.4g | %.4g | %.4g |\n",
                  in.name.c_str(), mode.c_str(), mode_out.iterations_run, iters, Median(mode_times), Median(ref_times),
                  Median(ref_times) / Median(mode_times), depth_max, depth_mean, index_max, index_mean);
    table << line;
    LOG_INFO << in.name << ": last mean update " << mode_out.last_mean_update << " samples";
    nlohmann::json row = ModeComparisonRow(f, in.name, iters, mode_out.iterations_run, num_threads, mode_times,
                                           ref_times, device, mode_peak, ref_peak);
    row["depth_max_abs_diff"] = depth_max;
    row["depth_mean_abs_diff"] = depth_mean;
    row["index_max_abs_diff_samples"] = index_max;
    row["index_mean_abs_diff_samples"] = index_mean;
    report.push_back(row);
  }
  PrintBenchResults(table.str(), report, f.json_path);
}

// Wall and process CPU seconds of each stage, one entry per run.
struct StageSamples {
  std::vector<double> total, features, cost, reg, iteration, upsample;

  void Add(const mvs::IGEVMVSTimings& t, bool with_total) {
    if (with_total) total.push_back(t.total);
    features.push_back(t.features);
    cost.push_back(t.cost_volume);
    reg.push_back(t.regularisation);
    iteration.push_back(Median(t.iterations));
    upsample.push_back(t.upsampling);
  }
  // The medians as a JSON object with the given key suffix ("_s" for wall, "" for CPU).
  nlohmann::json Medians(const std::string& suffix) const {
    return {{"features" + suffix, Median(features)},      {"cost_volume" + suffix, Median(cost)},
            {"regularisation" + suffix, Median(reg)},     {"gru_iteration" + suffix, Median(iteration)},
            {"upsampling" + suffix, Median(upsample)}};
  }
};

// One input of the main table: stage medians, peak memory; its table line(s) go to *table.
nlohmann::json BenchInput(const NetworkBenchFlags& f, mvs::IGEVMVS& net, const Input& in, const torch::Device& device,
                          int iters, int num_threads, std::ostringstream* table) {
  const bool cuda = device.is_cuda();
  const Size size{static_cast<int>(in.images.size(1)), static_cast<int>(in.images.size(3)),
                  static_cast<int>(in.images.size(4))};
  const std::string label = std::to_string(size.views) + "x" + std::to_string(size.height) + "x" + std::to_string(size.width);
  const auto forward = [&] { net->forward(in.images, in.proj, in.depth_min, in.depth_max); };
  net->set_iterations(1);
  for (int i = 0; i < f.warmup; ++i) forward();
  net->set_iterations(iters);
  ResetPeakRss();
  StageSamples wall, cpu;
  GpuPeak gpu_peak;
  if (cuda) wall.total = TimeSynchronised(net, device, f.repeats, label, forward, &gpu_peak);
  // On CUDA one more run, with the stage timers on, for the (unsynchronised) stage columns.
  for (int r = 0; r < (cuda ? 1 : f.repeats); ++r) {
    forward();
    if (cuda) Sync(device);
    wall.Add(net->timings(), /*with_total=*/!cuda);
    cpu.Add(net->cpu_timings(), /*with_total=*/true);
    LOG_INFO << label << " run " << r + 1 << "/" << f.repeats << ": " << net->timings().total << " s wall, "
             << net->cpu_timings().total << " s CPU" << (cuda ? " (stage timers on)" : "");
  }
  const double peak = ReadStatusMiB("VmHWM");
  nlohmann::json row = {{"views", size.views},     {"height", size.height},          {"width", size.width},
                        {"iterations", iters},     {"repeats", f.repeats},           {"reference_paths", f.reference},
                        {"total_s", Median(wall.total)}, {"total_runs_s", wall.total}, {"peak_rss_mib", peak}};
  row.update(wall.Medians("_s"));
  char line[512];
  if (cuda) {
    std::snprintf(line, sizeof(line), "| %dx%dx%d | %d | %.4f | %.4f | %.4f | %.4f | %.5f | %.4f | %.0f | %.0f | %.0f |\n",
                  size.views, size.height, size.width, iters, Median(wall.total), Median(wall.features),
                  Median(wall.cost), Median(wall.reg), Median(wall.iteration), Median(wall.upsample),
                  gpu_peak.allocated_mib, gpu_peak.reserved_mib, peak);
    *table << line;
    AddGpuRowFields(&row, f, gpu_peak, /*stages_synchronised=*/false);
    return row;
  }
  std::snprintf(line, sizeof(line), "| %dx%dx%d | %d | %.2f | %.2f | %.2f | %.2f | %.3f | %.2f | %.0f |\n", size.views,
                size.height, size.width, iters, Median(wall.total), Median(wall.features), Median(wall.cost),
                Median(wall.reg), Median(wall.iteration), Median(wall.upsample), peak);
  *table << line;
  std::snprintf(line, sizeof(line), "| (CPU s, all threads) | | %.2f | %.2f | %.2f | %.2f | %.3f | %.2f | |\n",
                Median(cpu.total), Median(cpu.features), Median(cpu.cost), Median(cpu.reg), Median(cpu.iteration),
                Median(cpu.upsample));
  *table << line;
  nlohmann::json cpu_s = cpu.Medians("");
  cpu_s["total"] = Median(cpu.total);
  row["threads"] = num_threads;
  row["winograd"] = !f.reference && !f.no_winograd && core::WinogradAvailable();
  row["caching_allocator"] = !f.system_allocator;
  row["cpu_s"] = cpu_s;
  return row;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"IGEV-MVS benchmark: median time per stage and peak memory"};
  std::string sizes_text = "5x512x640,5x1152x1600";
  int iters = 32;
  NetworkBenchFlags f;
  app.add_option("--sizes", sizes_text, "Comma-separated VxHxW inputs (views x height x width)");
  app.add_option("--iters", iters, "GRU iterations")->check(CLI::Range(1, 1000));
  AddNetworkBenchFlags(
      &app,
      {"Timed runs per size (median reported)", "Python-like paths: NCHW, grid_sample warping, unfused GRU",
       "Keep LibTorch's default CPU allocator (no block caching)",
       "Inputs from a fixture case file (imgs, proj_level_2, depth_min, depth_max)",
       "Compare bfloat16 inference (IGEVMVSOptions.bf16) with float32",
       "Compare adaptive iterations (stop when the mean |update| < T depth samples) with the full count"},
      &f);
  CLI11_PARSE(app, argc, argv);
  return igev::apps::RunReportingErrors("igev_bench_mvs", [&] {
    const std::vector<Size> sizes = ParseSizes(sizes_text);
    const torch::Device device(core::CheckDeviceName(f.device_name));
    const bool cuda = device.is_cuda();
    const int num_threads = SetUpNetworkBench(f, device);
    mvs::IGEVMVSOptions options;
    options.iterations = iters;
    if (f.no_winograd) options.winograd = false;
    if (f.reference) {
      options.channels_last = false;
      options.fused_gru = false;
      options.winograd = false;
      options.cost_volume = mvs::CostVolumeMode::kReference;
    }
    mvs::IGEVMVS net(options);
    if (!f.weights.empty()) core::LoadStateDictStrict(*net, core::LoadCheckpoint(f.weights, "module."), f.weights);
    net->eval();
    net->set_timing(true);
    // The mode's network, with the same weights (built outside InferenceMode: the fused GRU tracks
    // parameter versions).
    mvs::IGEVMVS mode_net{nullptr};
    if (f.CompareMode()) {
      mvs::IGEVMVSOptions mode_options = options;
      mode_options.bf16 = f.bf16;
      mode_options.adaptive_threshold = f.adaptive;
      mode_options.adaptive_min_iterations = f.adaptive_min;
      mode_net = mvs::IGEVMVS(mode_options);
      CopyWeights(net, mode_net);
    }
    if (cuda) {
      net->to(device);
      if (mode_net) mode_net->to(device);
    }
    torch::InferenceMode inference;
    // Built after the network so that the random images are those of earlier versions (same seed).
    std::vector<Input> inputs;
    if (!f.case_path.empty()) {
      inputs.push_back(CaseInput(f.case_path));
    } else {
      for (const Size& size : sizes) inputs.push_back(SyntheticInput(size));
    }
    if (f.CompareMode()) {
      CompareMode(f, net, mode_net, inputs, device, num_threads, iters, options.num_samples);
      return EXIT_SUCCESS;
    }
    LOG_INFO << "bench_mvs: " << num_threads << " threads, " << (f.reference ? "reference" : "optimised") << " paths, "
             << (f.system_allocator ? "system" : "caching") << " CPU allocator, oneDNN "
             << (at::hasMKLDNN() ? "available" : "absent");
    if (cuda) {
      LOG_INFO << "bench_mvs: on " << f.device_name << ", " << CudaSettings().dump();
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
    nlohmann::json report = nlohmann::json::array();
    for (const Input& host_in : inputs) {
      report.push_back(BenchInput(f, net, OnDevice(host_in, device), device, iters, num_threads, &table));
    }
    if (cuda) {
      table << "\n* stage columns: one extra run with the stage timers on; IGEVMVS's stage laps do not synchronise "
               "with the GPU, so they show when each stage was queued, not what it cost. total s: median of "
               "synchronised forwards.\n";
    }
    PrintBenchResults(table.str(), report, f.json_path);
    return EXIT_SUCCESS;
  });
}
