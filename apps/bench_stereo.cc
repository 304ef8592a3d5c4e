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
#include "apps/bench_device.h"
#include "apps/bench_util.h"
#include "io/base/check.h"
#include "io/base/file_util.h"
#include "io/base/logging.h"
#include "io/base/progress.h"
#include "stereo/core/cpu_allocator.h"
#include "stereo/core/runtime.h"
#include "stereo/core/winograd_conv.h"
#include "stereo/core/state_dict.h"
#include "stereo/igev_stereo.h"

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
                                  int warmup, int repeats, std::vector<double>* times, const std::string& label,
                                  const torch::Device& device, bool cuda_bf16, GpuPeak* gpu_peak) {
  CudaBf16Autocast autocast(cuda_bf16 && device.is_cuda());
  for (int i = 0; i < warmup; ++i) net->forward(left, right);
  stereo::IGEVStereoOutput out;
  if (device.is_cuda()) {
    net->set_timing(false);
    Sync(device);
    ResetGpuPeak(device);
    for (int r = 0; r < repeats; ++r) {
      Sync(device);
      Timer timer;
      out = net->forward(left, right);
      Sync(device);
      times->push_back(timer.ElapsedSeconds());
      LOG_INFO << label << " run " << r + 1 << ": total " << times->back() << " s (synchronised)";
    }
    *gpu_peak = ReadGpuPeak(device);
    net->set_timing(true);
    return out;
  }
  for (int r = 0; r < repeats; ++r) {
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

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"IGEV-Stereo benchmark: median time per stage and peak memory"};
  std::string sizes_text = "960x544,1248x384";
  std::string iters_text = "32,16";
  int repeats = 3, warmup = 1, threads = 0;
  std::string weights, json_path, profile_path;
  bool reference = false, channels_last_3d = false, system_allocator = false;
  app.add_option("--sizes", sizes_text, "Comma-separated WxH input sizes");
  app.add_option("--iters", iters_text, "Comma-separated GRU iteration counts");
  app.add_option("--repeats", repeats, "Timed runs per configuration (median reported)")->check(CLI::Range(1, 100));
  app.add_option("--warmup", warmup, "Untimed runs per size first (oneDNN primitive creation)")->check(CLI::Range(0, 10));
  app.add_option("--threads", threads, "CPU threads (0: all cores)");
  app.add_option("--weights", weights, "Checkpoint to load (default: seeded random weights; speed is the same)");
  app.add_flag("--reference", reference, "Python-like paths: no channels-last, unfused GRU, tensor-op volumes");
  bool no_winograd = false;
  app.add_flag("--no-winograd", no_winograd, "Direct convolutions in the update block (LibTorch's), not oneDNN's Winograd kernel");
  app.add_flag("--channels-last-3d", channels_last_3d, "Keep the 3-D volumes in channels-last-3d format");
  app.add_flag("--system-allocator", system_allocator,
               "LibTorch's default CPU allocator instead of the core's caching one (stereo/core/cpu_allocator.h)");
  app.add_option("--json", json_path, "Also write the results as JSON here");
  app.add_option("--profile", profile_path, "Write a LibTorch profiler trace of one run of the first configuration");
  bool probe = false;
  app.add_flag("--probe", probe,
               "First time the largest GRU convolution alone (256->384 channels, 3x3, channels-last, the 1/4 grid of "
               "960x544) and print its GFLOP/s: the machine's current ceiling for the update block");
  std::string case_path;
  bool bf16 = false;
  double adaptive = 0.0;
  int adaptive_min = 4;
  app.add_option("--case", case_path, "Take the pair from a fixture case file (left, right in 0..255)");
  app.add_flag("--bf16", bf16, "Compare bfloat16 inference (IGEVStereoOptions.bf16) with float32");
  app.add_option("--adaptive", adaptive,
                 "Compare adaptive iterations (stop when the mean |update| < T px) with the full count")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--adaptive-min", adaptive_min, "--adaptive: iterations always run")->check(CLI::Range(1, 1000));
  std::string device_name = "cpu";
  bool no_tf32 = false, cudnn_benchmark = false;
  app.add_option("--device", device_name, "cpu, cuda or cuda:N (a CUDA LibTorch; synchronised timing, peak GPU memory)");
  app.add_flag("--no-tf32", no_tf32, "CUDA: no TF32 in cuDNN convolutions and cuBLAS matmuls (LibTorch's default allows it in cuDNN)");
  app.add_flag("--cudnn-benchmark", cudnn_benchmark, "CUDA: let cuDNN time its algorithms per shape (cudnn.benchmark)");
  CLI11_PARSE(app, argc, argv);
  return igev::apps::RunReportingErrors("igev_bench_stereo", [&] {
    const auto sizes = ParseSizes(sizes_text);
    const std::vector<int> iters_list = ParseInts(iters_text);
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
    if (!system_allocator) core::EnableCachingCpuAllocator();
    torch::manual_seed(0);
    stereo::IGEVStereoOptions options;
    if (no_winograd) options.winograd = false;
    if (reference) {
      options.channels_last = false;
      options.fused_gru = false;
      options.winograd = false;
      options.volume_mode = stereo::VolumeMode::kReference;
    }
    options.channels_last_3d = channels_last_3d;
    stereo::IGEVStereo net(options);
    if (!weights.empty()) core::LoadStateDictStrict(*net, core::LoadCheckpoint(weights, "module."), weights);
    net->eval();
    net->set_timing(true);
    // The mode's network (built outside InferenceMode: the fused GRU tracks parameter versions).
    stereo::IGEVStereo mode_net{nullptr};
    if (bf16 || adaptive > 0) {
      stereo::IGEVStereoOptions mode_options = options;
      mode_options.bf16 = bf16;
      mode_options.adaptive_threshold = adaptive;
      mode_options.adaptive_min_iterations = adaptive_min;
      mode_net = stereo::IGEVStereo(mode_options);
      {
        torch::NoGradGuard no_grad;
        // The same weights (random ones too).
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
    // The pairs: random images of the sizes (built here, after the network, as before), or the case's.
    struct Pair {
      std::string name;
      int width = 0, height = 0;
      torch::Tensor left, right;  // undefined: random images of width × height, drawn when used
    };
    std::vector<Pair> pairs;
    if (!case_path.empty()) {
      const std::map<std::string, torch::Tensor> fx = core::LoadTensorFile(case_path);
      if (!fx.count("left") || !fx.count("right")) THROW_DATA_ERROR(case_path) << "no 'left'/'right' tensors";
      const torch::Tensor l = fx.at("left").to(torch::kFloat32), r = fx.at("right").to(torch::kFloat32);
      pairs.push_back({std::to_string(l.size(3)) + "x" + std::to_string(l.size(2)) + " (case)",
                       static_cast<int>(l.size(3)), static_cast<int>(l.size(2)), l, r});
    }
    if (bf16 || adaptive > 0) {
      if (pairs.empty()) {
        for (const auto& [w, h] : sizes) {
          const torch::Tensor left = torch::rand({1, 3, h, w}) * 255;
          pairs.push_back({std::to_string(w) + "x" + std::to_string(h), w, h, left, torch::roll(left, {-8}, {3})});
        }
      }
      mode_net->eval();
      mode_net->set_timing(true);
      const std::string mode = std::string(bf16 ? "bf16" : "fp32") +
                               (adaptive > 0 ? " adaptive " + std::to_string(adaptive) : std::string());
      LOG_INFO << "bench_stereo: " << (cuda ? device_name + " (" + CudaSettings().dump() + ")" : std::to_string(num_threads) + " threads")
               << ", mode '" << mode << "' against float32, " << (weights.empty() ? "random weights" : "weights " + weights);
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
              TimeRuns(mode_net, pair_left, pair_right, warmup, repeats, &mode_times, mode, device, bf16, &mode_peak);
          const stereo::IGEVStereoOutput ref_out =
              TimeRuns(net, pair_left, pair_right, warmup, repeats, &ref_times, "fp32", device, false, &ref_peak);
          const torch::Tensor diff = (mode_out.disparity - ref_out.disparity).abs();
          const double max_diff = diff.max().item<double>(), mean_diff = diff.mean().item<double>();
          char line[512];
          std::snprintf(line, sizeof(line),
                        cuda ? "| %s | %s | %d/%d | %.4f | %.4f | %.2f | %.4g | %.4g |\n"
                             : "| %s | %s | %d/%d | %.2f | %.2f | %.2f | %.4g | %.4g |\n",
                        pair.name.c_str(),
                        mode.c_str(), mode_out.iterations_run, iters, Median(mode_times), Median(ref_times),
                        Median(ref_times) / Median(mode_times), max_diff, mean_diff);
          modes << line;
          LOG_INFO << pair.name << " iters " << iters << ": mode runs " << nlohmann::json(mode_times).dump()
                   << " s, fp32 runs " << nlohmann::json(ref_times).dump() << " s, last mean update "
                   << mode_out.last_mean_update << " px";
          mode_report.push_back({{"input", pair.name},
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
                                 {"disparity_max_abs_diff_px", max_diff},
                                 {"disparity_mean_abs_diff_px", mean_diff},
                                 {"weights", weights.empty() ? "random" : weights}});
          if (cuda) {
            nlohmann::json& row = mode_report.back();
            row["device"] = device_name;
            row["bf16_path"] = bf16 ? "cuda_autocast_whole_forward" : "none";
            row["mode_peak_gpu_allocated_mib"] = mode_peak.allocated_mib;
            row["mode_peak_gpu_reserved_mib"] = mode_peak.reserved_mib;
            row["fp32_peak_gpu_allocated_mib"] = ref_peak.allocated_mib;
            row["fp32_peak_gpu_reserved_mib"] = ref_peak.reserved_mib;
            row["cuda"] = CudaSettings();
            LOG_INFO << pair.name << " iters " << iters << ": peak GPU memory allocated/reserved MiB: mode "
                     << mode_peak.allocated_mib << "/" << mode_peak.reserved_mib << ", fp32 " << ref_peak.allocated_mib
                     << "/" << ref_peak.reserved_mib;
          }
        }
      }
      std::cout << modes.str() << std::flush;
      if (!json_path.empty()) {
        WriteFileAtomically(json_path, [&](std::ostream& out) { out << mode_report.dump(2) << "\n"; }, /*binary=*/false);
      }
      return EXIT_SUCCESS;
    }
    if (probe) {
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
    LOG_INFO << "bench_stereo: " << num_threads << " threads, " << (reference ? "reference" : "optimised")
             << " paths, oneDNN " << (at::hasMKLDNN() ? "available" : "absent") << ", "
             << (system_allocator ? "system" : "caching") << " CPU allocator";
    if (cuda) {
      LOG_INFO << "bench_stereo: on " << device_name << ", " << CudaSettings().dump();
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
      const int w = static_cast<int>(left.size(3)), h = static_cast<int>(left.size(2));
      for (int i = 0; i < warmup; ++i) {
        net->set_iterations(1);
        net->forward(left, right);
      }
      for (int iters : iters_list) {
        net->set_iterations(iters);
        ResetPeakRss();
        if (!profile_path.empty()) {
          torch::autograd::profiler::RecordProfile profile(profile_path);
          net->forward(left, right);
          LOG_INFO << "profiler trace of one " << w << "x" << h << " run with " << iters << " iterations -> " << profile_path;
          profile_path.clear();
          ResetPeakRss();
        }
        std::vector<double> total, cpu_total, features, cost, agg, context, geo, lookup, update, upsample;
        GpuPeak gpu_peak;
        if (cuda) {
          // Timed runs: synchronised around each forward, stage timers off.
          net->set_timing(false);
          Sync(device);
          ResetGpuPeak(device);
          for (int r = 0; r < repeats; ++r) {
            Sync(device);
            Timer timer;
            net->forward(left, right);
            Sync(device);
            total.push_back(timer.ElapsedSeconds());
            LOG_INFO << w << "x" << h << " iters " << iters << " run " << r + 1 << "/" << repeats << ": "
                     << total.back() << " s (synchronised)";
          }
          gpu_peak = ReadGpuPeak(device);
          net->set_timing(true);
        }
        // On CUDA one more run, with the (synchronising) stage timers on, for the stage columns.
        for (int r = 0; r < (cuda ? 1 : repeats); ++r) {
          net->forward(left, right);
          const stereo::IGEVStereoTimings& t = net->timings();
          if (!cuda) total.push_back(t.total);
          cpu_total.push_back(net->cpu_timings().total / num_threads);
          features.push_back(t.features);
          cost.push_back(t.cost_volume);
          agg.push_back(t.aggregation);
          context.push_back(t.context);
          geo.push_back(t.geo_volume);
          lookup.push_back(t.lookup);
          update.push_back(t.update);
          upsample.push_back(t.upsample);
          const stereo::IGEVStereoTimings& c = net->cpu_timings();
          LOG_INFO << w << "x" << h << " iters " << iters << " run " << r + 1 << "/" << repeats << ": " << t.total
                   << " s wall, CPU s (all threads): features " << c.features << ", cost volume " << c.cost_volume
                   << ", aggregation " << c.aggregation << ", context " << c.context << ", geo volume " << c.geo_volume
                   << ", lookup " << c.lookup << ", update " << c.update << ", upsample " << c.upsample << ", total "
                   << c.total;
        }
        const double peak = ReadStatusMiB("VmHWM");
        char line[512];
        if (cuda) {
          std::snprintf(line, sizeof(line),
                        "| %dx%d | %d | %.4f | %.4f | %.4f | %.4f | %.4f | %.4f | %.5f | %.5f | %.4f | %.0f | %.0f | %.0f |\n",
                        w, h, iters, Median(total), Median(features), Median(cost), Median(agg), Median(context),
                        Median(geo), Median(lookup) / iters, Median(update) / iters, Median(upsample),
                        gpu_peak.allocated_mib, gpu_peak.reserved_mib, peak);
          table << line;
          report.push_back({{"width", w},
                            {"height", h},
                            {"iterations", iters},
                            {"repeats", repeats},
                            {"device", device_name},
                            {"reference_paths", reference},
                            {"total_s", Median(total)},
                            {"total_runs_s", total},
                            {"stage_times_synchronised", true},
                            {"features_s", Median(features)},
                            {"cost_volume_s", Median(cost)},
                            {"aggregation_s", Median(agg)},
                            {"context_s", Median(context)},
                            {"geo_volume_s", Median(geo)},
                            {"lookup_s", Median(lookup)},
                            {"update_s", Median(update)},
                            {"upsample_s", Median(upsample)},
                            {"peak_gpu_allocated_mib", gpu_peak.allocated_mib},
                            {"peak_gpu_reserved_mib", gpu_peak.reserved_mib},
                            {"peak_rss_mib", peak},
                            {"cuda", CudaSettings()}});
          continue;
        }
        std::snprintf(line, sizeof(line),
                      "| %dx%d | %d | %.2f | %.2f | %.2f | %.2f | %.2f | %.2f | %.2f | %.4f | %.3f | %.2f | %.0f |\n", w, h,
                      iters, Median(total), Median(cpu_total), Median(features), Median(cost), Median(agg), Median(context),
                      Median(geo), Median(lookup) / iters, Median(update) / iters, Median(upsample), peak);
        table << line;
        report.push_back({{"width", w},
                          {"height", h},
                          {"iterations", iters},
                          {"repeats", repeats},
                          {"threads", num_threads},
                          {"reference_paths", reference},
                        {"winograd", !reference && !no_winograd && core::WinogradAvailable()},
                          {"total_s", Median(total)},
                          {"total_runs_s", total},
                          {"cpu_per_thread_s", Median(cpu_total)},
                          {"features_s", Median(features)},
                          {"cost_volume_s", Median(cost)},
                          {"aggregation_s", Median(agg)},
                          {"context_s", Median(context)},
                          {"geo_volume_s", Median(geo)},
                          {"lookup_s", Median(lookup)},
                          {"update_s", Median(update)},
                          {"upsample_s", Median(upsample)},
                          {"peak_rss_mib", peak}});
      }
    }
    if (cuda) {
      table << "\n* stage columns: one extra run with the stage timers on (each stage synchronised with the GPU). "
               "total s: median of synchronised forwards with the timers off.\n";
    }
    std::cout << table.str() << std::flush;
    if (!json_path.empty()) {
      WriteFileAtomically(json_path, [&](std::ostream& out) { out << report.dump(2) << "\n"; }, /*binary=*/false);
    }
    return EXIT_SUCCESS;
  });
}
