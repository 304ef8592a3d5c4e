// bench_stereo: speed and memory of the IGEV-Stereo network on synthetic pairs.
//
//   bench_stereo [--sizes 960x544,1248x384] [--iters 32,16] [--repeats 3] [--warmup 1]
//                [--threads 0] [--weights W] [--reference] [--json out.json]
//                [--case case.pt] [--bf16] [--adaptive T [--adaptive-min 4]]
//                [--device cpu|cuda|cuda:N [--no-tf32] [--cudnn-benchmark]]
//
// For every size × iteration count: median wall time of the whole forward (test mode, inference
// mode, float32) and of each stage (features, cost volume, aggregation, context, geometry
// volume, lookups, update block, upsampling; per-iteration figures are the stage total / iters),
// and the peak resident memory of the process during the runs (VmHWM after resetting it through
// /proc/self/clear_refs). The process CPU time of each run is reported too: on a shared machine
// the wall time depends on the load, while CPU time / threads estimates the time the run would
// take with the cores to itself. --reference runs the code paths that follow the Python ops one
// to one (no channels-last, unfused GRU, tensor-op volumes) to show what the speed-ups buy.
// --profile FILE records one extra run of the first configuration with the LibTorch profiler
// (chrome://tracing JSON, one event per ATen op). --case takes the pair (left, right in 0..255)
// from a fixture file such as ../shared/fixtures/igev_stereo/case_a.pt instead of random images.
//
// Opt-in modes (--bf16, --adaptive T): the table then compares the mode with the float32
// full-iteration network on the same inputs and weights: median times of both, the iterations
// the mode ran, and max / mean |difference| of the final disparity in pixels. Random weights and
// random images make the convergence of --adaptive meaningless: say so when reporting them.
//
// --device cuda (a CUDA LibTorch; docs/gpu.md): the network and the pairs on the GPU. Every timed
// forward is bracketed by torch::cuda::synchronize(), so the median total is the GPU's time; the
// timed runs run with the stage timers off, and one extra run with them on gives the stage columns
// (IGEVStereo's stage timer synchronises on CUDA, so these are the stages' GPU times, at the cost of
// one synchronisation per stage). Peak GPU memory is the CUDA caching allocator's peak of allocated
// and of reserved bytes over the timed runs (its cache emptied and its peaks reset before each
// configuration), read through c10/cuda when the build has IGEV_WITH_CUDA (apps/bench_stereo.cmake),
// else -1. --bf16 on CUDA runs the mode network under CUDA autocast to bfloat16 for the whole
// forward (IGEVStereoOptions.bf16 is CPU autocast, per stage, and does nothing on CUDA); the
// authors' mixed_precision is autocast over almost the whole forward too. TF32: LibTorch's defaults
// (cuDNN convolutions may use TF32, cuBLAS matmuls not) unless --no-tf32. --probe and --profile run
// on the device too.
#include <CLI/CLI.hpp>
#include <ATen/autocast_mode.h>
#include <nlohmann/json.hpp>
#include <torch/csrc/autograd/profiler_legacy.h>
#include <torch/cuda.h>
#include <torch/torch.h>

#include <algorithm>
#include <ctime>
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
#include "stereo/core/runtime.h"
#include "stereo/core/state_dict.h"
#include "stereo/core/winograd_conv.h"
#include "stereo/igev_stereo.h"

namespace {

using namespace igev;
using namespace igev::apps;

std::vector<std::pair<int, int>> ParseSizes(const std::string& text) {
  std::vector<std::pair<int, int>> sizes;
  std::stringstream s(text);
  std::string item;
  while (std::getline(s, item, ',')) {
    int w = 0, h = 0;
    char x = 0;
    std::istringstream is(item);
    if (!(is >> w >> x >> h) || x != 'x' || w <= 0 || h <= 0) throw Error("bad size '" + item + "' (expected WxH)");
    sizes.emplace_back(w, h);
  }
  return sizes;
}

std::vector<int> ParseInts(const std::string& text) {
  std::vector<int> out;
  std::stringstream s(text);
  std::string item;
  while (std::getline(s, item, ',')) out.push_back(std::stoi(item));
  return out;
}

// Median over `repeats` timed forwards (after `warmup` untimed ones); the last output. Logs the
// stage times (wall / process CPU seconds) of every run. On CUDA each timed forward is synchronised
// before and after (stage timers off), bf16 runs under CUDA autocast, and *gpu_peak receives the
// allocator's peaks over the timed runs.
stereo::IGEVStereoOutput TimeRuns(stereo::IGEVStereo& net, const torch::Tensor& left, const torch::Tensor& right,
                                  const NetworkBenchFlags& f, std::vector<double>* times, const std::string& label,
                                  const torch::Device& device, bool cuda_bf16, GpuPeak* gpu_peak) {
  CudaBf16Autocast autocast(cuda_bf16 && device.is_cuda());
  for (int i = 0; i < f.warmup; ++i) net->forward(left, right);
  stereo::IGEVStereoOutput out;
  if (device.is_cuda()) {
    *times = TimeSynchronised(net, device, f.repeats, label, [&] { out = net->forward(left, right); }, gpu_peak);
    return out;
  }
  for (int r = 0; r < f.repeats; ++r) {
    out = net->forward(left, right);
    const stereo::IGEVStereoTimings& t = net->timings();
    const stereo::IGEVStereoTimings& c = net->cpu_timings();
    times->push_back(t.total);
    LOG_INFO << label << " run " << r + 1 << ": total " << t.total << " s (CPU " << c.total << "), features "
             << t.features << " (" << c.features << "), cost volume " << t.cost_volume << " (" << c.cost_volume
             << "), aggregation " << t.aggregation << " (" << c.aggregation << "), context " << t.context << " ("
             << c.context << "), geo volume " << t.geo_volume << " (" << c.geo_volume << "), lookup " << t.lookup
             << " (" << c.lookup << "), update " << t.update << " (" << c.update << "), upsample " << t.upsample
             << " (" << c.upsample << ")";
  }
  return out;
}

// A benchmark pair: the case's images, or random images of width x height drawn when used.
struct Pair {
  std::string name;
  int width = 0, height = 0;
  torch::Tensor left, right;  // undefined: random images of width × height, drawn when used
};

Pair CasePair(const std::string& path) {
  const std::map<std::string, torch::Tensor> fx = core::LoadTensorFile(path);
  if (!fx.count("left") || !fx.count("right")) THROW_DATA_ERROR(path) << "no 'left'/'right' tensors";
  const torch::Tensor l = fx.at("left").to(torch::kFloat32), r = fx.at("right").to(torch::kFloat32);
  return {std::to_string(l.size(3)) + "x" + std::to_string(l.size(2)) + " (case)", static_cast<int>(l.size(3)),
          static_cast<int>(l.size(2)), l, r};
}

// --bf16 / --adaptive: the mode network against the float32 one on every pair and iteration count.
void CompareMode(const NetworkBenchFlags& f, stereo::IGEVStereo& net, stereo::IGEVStereo& mode_net,
                 std::vector<Pair> pairs, const std::vector<std::pair<int, int>>& sizes,
                 const std::vector<int>& iters_list, const torch::Device& device, int num_threads) {
  if (pairs.empty()) {
    for (const auto& [w, h] : sizes) {
      const torch::Tensor left = torch::rand({1, 3, h, w}) * 255;
      pairs.push_back({std::to_string(w) + "x" + std::to_string(h), w, h, left, torch::roll(left, {-8}, {3})});
    }
  }
  mode_net->eval();
  mode_net->set_timing(true);
  const std::string mode = f.ModeName();
  LOG_INFO << "bench_stereo: "
           << (device.is_cuda() ? f.device_name + " (" + CudaSettings().dump() + ")" : std::to_string(num_threads) + " threads")
           << ", mode '" << mode << "' against float32, " << (f.weights.empty() ? "random weights" : "weights " + f.weights);
  std::ostringstream modes;
  modes << "| input | mode | iters run | mode s | fp32 s | speed-up | disparity max px | disparity mean px |\n"
           "|---|---|---|---|---|---|---|---|\n";
  nlohmann::json mode_report = nlohmann::json::array();
  for (const Pair& pair : pairs) {
    const torch::Tensor pair_left = pair.left.to(device), pair_right = pair.right.to(device);
    for (int iters : iters_list) {
      net->set_iterations(iters);
      mode_net->set_iterations(iters);
      std::vector<double> mode_times, ref_times;
      GpuPeak mode_peak, ref_peak;
      const stereo::IGEVStereoOutput mode_out =
          TimeRuns(mode_net, pair_left, pair_right, f, &mode_times, mode, device, f.bf16, &mode_peak);
      const stereo::IGEVStereoOutput ref_out =
          TimeRuns(net, pair_left, pair_right, f, &ref_times, "fp32", device, false, &ref_peak);
      const torch::Tensor diff = (mode_out.disparity - ref_out.disparity).abs();
      const double max_diff = diff.max().item<double>(), mean_diff = diff.mean().item<double>();
      char line[512];
      std::snprintf(line, sizeof(line),
                    device.is_cuda() ? "| %s | %s | %d/%d | %.4f | %.4f | %.2f | %.4g | %.4g |\n"
                                     : "| %s | %s | %d/%d | %.2f | %.2f | %.2f | %.4g | %.4g |\n",
                    pair.name.c_str(), mode.c_str(), mode_out.iterations_run, iters, Median(mode_times),
                    Median(ref_times), Median(ref_times) / Median(mode_times), max_diff, mean_diff);
      modes << line;
      LOG_INFO << pair.name << " iters " << iters << ": last mean update " << mode_out.last_mean_update << " px";
      nlohmann::json row = ModeComparisonRow(f, pair.name, iters, mode_out.iterations_run, num_threads, mode_times,
                                             ref_times, device, mode_peak, ref_peak);
      row["disparity_max_abs_diff_px"] = max_diff;
      row["disparity_mean_abs_diff_px"] = mean_diff;
      mode_report.push_back(row);
    }
  }
  PrintBenchResults(modes.str(), mode_report, f.json_path);
}

// The largest GRU convolution alone (256->384 channels, 3x3, channels-last, the 1/4 grid of 960x544):
// the machine's current ceiling for the update block.
void ProbeConvolution(const torch::Device& device, int num_threads) {
  const torch::Tensor x = torch::randn({1, 256, 136, 240}).contiguous(torch::MemoryFormat::ChannelsLast).to(device);
  const torch::Tensor wt = torch::randn({384, 256, 3, 3}).contiguous(torch::MemoryFormat::ChannelsLast).to(device);
  const double gflop = 2.0 * 136 * 240 * 384 * 256 * 9 / 1e9;
  torch::nn::functional::conv2d(x, wt, torch::nn::functional::Conv2dFuncOptions().padding(1));
  std::vector<double> wall, cpu;
  for (int i = 0; i < 5; ++i) {
    Sync(device);
    Timer t;
    const double c0 = static_cast<double>(std::clock()) / CLOCKS_PER_SEC;
    torch::nn::functional::conv2d(x, wt, torch::nn::functional::Conv2dFuncOptions().padding(1));
    Sync(device);
    wall.push_back(t.ElapsedSeconds());
    cpu.push_back(static_cast<double>(std::clock()) / CLOCKS_PER_SEC - c0);
  }
  LOG_INFO << "probe conv " << gflop << " GFLOP: median " << gflop / Median(wall) << " GFLOP/s wall, "
           << gflop / Median(cpu) * num_threads << " GFLOP/s per " << num_threads << " busy threads (from CPU time)";
}

// Wall seconds of each stage, one entry per run, and the CPU seconds per thread of the whole forward.
struct StageSamples {
  std::vector<double> total, cpu_total, features, cost, agg, context, geo, lookup, update, upsample;

  void Add(const stereo::IGEVStereoTimings& t) {
    features.push_back(t.features);
    cost.push_back(t.cost_volume);
    agg.push_back(t.aggregation);
    context.push_back(t.context);
    geo.push_back(t.geo_volume);
    lookup.push_back(t.lookup);
    update.push_back(t.update);
    upsample.push_back(t.upsample);
  }
  nlohmann::json Medians() const {
    return {{"features_s", Median(features)}, {"cost_volume_s", Median(cost)}, {"aggregation_s", Median(agg)},
            {"context_s", Median(context)},   {"geo_volume_s", Median(geo)},   {"lookup_s", Median(lookup)},
            {"update_s", Median(update)},     {"upsample_s", Median(upsample)}};
  }
};

// One size and iteration count of the main table: stage medians, peak memory; its line goes to *table.
nlohmann::json BenchConfiguration(const NetworkBenchFlags& f, stereo::IGEVStereo& net, const torch::Tensor& left,
                                  const torch::Tensor& right, int iters, const torch::Device& device, int num_threads,
                                  std::string* profile_path, std::ostringstream* table) {
  const bool cuda = device.is_cuda();
  const int w = static_cast<int>(left.size(3)), h = static_cast<int>(left.size(2));
  const std::string label = std::to_string(w) + "x" + std::to_string(h) + " iters " + std::to_string(iters);
  net->set_iterations(iters);
  ResetPeakRss();
  if (!profile_path->empty()) {
    torch::autograd::profiler::RecordProfile profile(*profile_path);
    net->forward(left, right);
    LOG_INFO << "profiler trace of one " << w << "x" << h << " run with " << iters << " iterations -> " << *profile_path;
    profile_path->clear();
    ResetPeakRss();
  }
  StageSamples s;
  GpuPeak gpu_peak;
  if (cuda) s.total = TimeSynchronised(net, device, f.repeats, label, [&] { net->forward(left, right); }, &gpu_peak);
  // On CUDA one more run, with the (synchronising) stage timers on, for the stage columns.
  for (int r = 0; r < (cuda ? 1 : f.repeats); ++r) {
    net->forward(left, right);
    const stereo::IGEVStereoTimings& t = net->timings();
    if (!cuda) s.total.push_back(t.total);
    s.cpu_total.push_back(net->cpu_timings().total / num_threads);
    s.Add(t);
    const stereo::IGEVStereoTimings& c = net->cpu_timings();
    LOG_INFO << label << " run " << r + 1 << "/" << f.repeats << ": " << t.total
             << " s wall, CPU s (all threads): features " << c.features << ", cost volume " << c.cost_volume
             << ", aggregation " << c.aggregation << ", context " << c.context << ", geo volume " << c.geo_volume
             << ", lookup " << c.lookup << ", update " << c.update << ", upsample " << c.upsample << ", total "
             << c.total;
  }
  const double peak = ReadStatusMiB("VmHWM");
  nlohmann::json row = {{"width", w},           {"height", h},
                        {"iterations", iters},  {"repeats", f.repeats},
                        {"reference_paths", f.reference}, {"total_s", Median(s.total)},
                        {"total_runs_s", s.total}, {"peak_rss_mib", peak}};
  row.update(s.Medians());
  char line[512];
  if (cuda) {
    std::snprintf(line, sizeof(line),
                  "| %dx%d | %d | %.4f | %.4f | %.4f | %.4f | %.4f | %.4f | %.5f | %.5f | %.4f | %.0f | %.0f | %.0f |\n",
                  w, h, iters, Median(s.total), Median(s.features), Median(s.cost), Median(s.agg), Median(s.context),
                  Median(s.geo), Median(s.lookup) / iters, Median(s.update) / iters, Median(s.upsample),
                  gpu_peak.allocated_mib, gpu_peak.reserved_mib, peak);
    *table << line;
    AddGpuRowFields(&row, f, gpu_peak, /*stages_synchronised=*/true);
    return row;
  }
  std::snprintf(line, sizeof(line),
                "| %dx%d | %d | %.2f | %.2f | %.2f | %.2f | %.2f | %.2f | %.2f | %.4f | %.3f | %.2f | %.0f |\n", w, h,
                iters, Median(s.total), Median(s.cpu_total), Median(s.features), Median(s.cost), Median(s.agg),
                Median(s.context), Median(s.geo), Median(s.lookup) / iters, Median(s.update) / iters,
                Median(s.upsample), peak);
  *table << line;
  row["threads"] = num_threads;
  row["winograd"] = !f.reference && !f.no_winograd && core::WinogradAvailable();
  row["cpu_per_thread_s"] = Median(s.cpu_total);
  return row;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"IGEV-Stereo benchmark: median time per stage and peak memory"};
  std::string sizes_text = "960x544,1248x384";
  std::string iters_text = "32,16";
  std::string profile_path;
  bool channels_last_3d = false, probe = false;
  NetworkBenchFlags f;
  app.add_option("--sizes", sizes_text, "Comma-separated WxH input sizes");
  app.add_option("--iters", iters_text, "Comma-separated GRU iteration counts");
  AddNetworkBenchFlags(
      &app,
      {"Timed runs per configuration (median reported)",
       "Python-like paths: no channels-last, unfused GRU, tensor-op volumes",
       "LibTorch's default CPU allocator instead of the core's caching one (stereo/core/cpu_allocator.h)",
       "Take the pair from a fixture case file (left, right in 0..255)",
       "Compare bfloat16 inference (IGEVStereoOptions.bf16) with float32",
       "Compare adaptive iterations (stop when the mean |update| < T px) with the full count"},
      &f);
  app.add_flag("--channels-last-3d", channels_last_3d, "Keep the 3-D volumes in channels-last-3d format");
  app.add_option("--profile", profile_path, "Write a LibTorch profiler trace of one run of the first configuration");
  app.add_flag("--probe", probe,
               "First time the largest GRU convolution alone (256->384 channels, 3x3, channels-last, the 1/4 grid of "
               "960x544) and print its GFLOP/s: the machine's current ceiling for the update block");
  CLI11_PARSE(app, argc, argv);
  return igev::apps::RunReportingErrors("igev_bench_stereo", [&] {
    const auto sizes = ParseSizes(sizes_text);
    const std::vector<int> iters_list = ParseInts(iters_text);
    const torch::Device device(core::CheckDeviceName(f.device_name));
    const bool cuda = device.is_cuda();
    const int num_threads = SetUpNetworkBench(f, device);
    stereo::IGEVStereoOptions options;
    if (f.no_winograd) options.winograd = false;
    if (f.reference) {
      options.channels_last = false;
      options.fused_gru = false;
      options.winograd = false;
      options.volume_mode = stereo::VolumeMode::kReference;
    }
    options.channels_last_3d = channels_last_3d;
    stereo::IGEVStereo net(options);
    if (!f.weights.empty()) core::LoadStateDictStrict(*net, core::LoadCheckpoint(f.weights, "module."), f.weights);
    net->eval();
    net->set_timing(true);
    // The mode's network, with the same weights (built outside InferenceMode: the fused GRU tracks
    // parameter versions).
    stereo::IGEVStereo mode_net{nullptr};
    if (f.CompareMode()) {
      stereo::IGEVStereoOptions mode_options = options;
      mode_options.bf16 = f.bf16;
      mode_options.adaptive_threshold = f.adaptive;
      mode_options.adaptive_min_iterations = f.adaptive_min;
      mode_net = stereo::IGEVStereo(mode_options);
      CopyWeights(net, mode_net);
    }
    if (cuda) {
      net->to(device);
      if (mode_net) mode_net->to(device);
    }
    torch::InferenceMode inference;
    // The pairs: random images of the sizes (drawn after the network, as before), or the case's.
    std::vector<Pair> pairs;
    if (!f.case_path.empty()) pairs.push_back(CasePair(f.case_path));
    if (f.CompareMode()) {
      CompareMode(f, net, mode_net, pairs, sizes, iters_list, device, num_threads);
      return EXIT_SUCCESS;
    }
    if (probe) ProbeConvolution(device, num_threads);
    LOG_INFO << "bench_stereo: " << num_threads << " threads, " << (f.reference ? "reference" : "optimised")
             << " paths, oneDNN " << (at::hasMKLDNN() ? "available" : "absent") << ", "
             << (f.system_allocator ? "system" : "caching") << " CPU allocator";
    if (cuda) {
      LOG_INFO << "bench_stereo: on " << f.device_name << ", " << CudaSettings().dump();
    }
    nlohmann::json report = nlohmann::json::array();
    std::ostringstream table;
    if (cuda) {
      table << "| size (WxH) | iters | total s | features* | cost vol* | aggregation* | context* | geo vol* | "
               "lookup/it* | update/it* | upsample* | peak GPU allocated MiB | peak GPU reserved MiB | peak RSS MiB |\n"
               "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n";
    } else {
      table << "| size (WxH) | iters | total s | CPU s / threads | features | cost vol | aggregation | context | geo vol | "
               "lookup/it | update/it | upsample | peak RSS MiB |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|\n";
    }
    if (pairs.empty()) {
      for (const auto& [w, h] : sizes) pairs.push_back({std::to_string(w) + "x" + std::to_string(h), w, h, {}, {}});
    }
    for (const Pair& pair : pairs) {
      // Random pairs are drawn here, in the loop, as before (the same numbers for the same seed).
      const torch::Tensor host_left =
          pair.left.defined() ? pair.left : torch::rand({1, 3, pair.height, pair.width}) * 255;
      const torch::Tensor host_right = pair.right.defined() ? pair.right : torch::roll(host_left, {-8}, {3});
      const torch::Tensor left = host_left.to(device), right = host_right.to(device);
      for (int i = 0; i < f.warmup; ++i) {
        net->set_iterations(1);
        net->forward(left, right);
      }
      for (int iters : iters_list) {
        report.push_back(BenchConfiguration(f, net, left, right, iters, device, num_threads, &profile_path, &table));
      }
    }
    if (cuda) {
      table << "\n* stage columns: one extra run with the stage timers on (each stage synchronised with the GPU). "
               "total s: median of synchronised forwards with the timers off.\n";
    }
    PrintBenchResults(table.str(), report, f.json_path);
    return EXIT_SUCCESS;
  });
}
