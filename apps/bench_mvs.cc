// bench_mvs: speed and memory of the IGEV-MVS network on synthetic inputs.
//
//   bench_mvs [--sizes 5x512x640,5x1152x1600] [--iters 32] [--repeats 3] [--warmup 1]
//             [--threads 0] [--weights W] [--reference] [--json out.json]
//             [--case case.pt]
//             [--bf16] [--adaptive T [--adaptive-min 4]]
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
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>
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
#include "apps/bench_util.h"
#include "io/base/check.h"
#include "io/base/file_util.h"
#include "io/base/logging.h"
#include "mvs/igev_mvs.h"
#include "stereo/core/cpu_allocator.h"
#include "stereo/core/runtime.h"
#include "stereo/core/winograd_conv.h"
#include "stereo/core/state_dict.h"

namespace {

using namespace igev;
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

// Median over `repeats` timed forwards of `net` (after `warmup` untimed ones); the last output.
// Logs the stage times (wall / process CPU seconds) of every run.
mvs::IGEVMVSOutput TimeRuns(mvs::IGEVMVS& net, const Input& in, int warmup, int repeats, std::vector<double>* times,
                            const std::string& label) {
  for (int i = 0; i < warmup; ++i) net->forward(in.images, in.proj, in.depth_min, in.depth_max);
  mvs::IGEVMVSOutput out;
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
  CLI11_PARSE(app, argc, argv);
  return igev::apps::RunReportingErrors("igev_bench", [&] {
    const std::vector<Size> sizes = ParseSizes(sizes_text);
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
      LOG_INFO << "bench_mvs: " << num_threads << " threads, mode '" << mode << "' against float32 with " << iters
               << " iterations, " << (weights.empty() ? "random weights" : "weights " + weights);
      std::ostringstream table;
      table << "| input | mode | iters run | mode s | fp32 s | speed-up | depth max | depth mean | index max (samples) | "
               "index mean (samples) |\n|---|---|---|---|---|---|---|---|---|---|\n";
      for (const Input& in : inputs) {
        std::vector<double> mode_times, ref_times;
        const mvs::IGEVMVSOutput mode_out = TimeRuns(mode_net, in, warmup, repeats, &mode_times, mode);
        const mvs::IGEVMVSOutput ref_out = TimeRuns(net, in, warmup, repeats, &ref_times, "fp32");
        const torch::Tensor dd = (mode_out.depth - ref_out.depth).abs();
        const double samples = options.num_samples - 1;
        const torch::Tensor di = (mode_out.index - ref_out.index).abs() * samples;
        const double depth_max = dd.max().item<double>(), depth_mean = dd.mean().item<double>();
        const double index_max = di.max().item<double>(), index_mean = di.mean().item<double>();
        char line[512];
        std::snprintf(line, sizeof(line), "| %s | %s | %d/%d | %.2f | %.2f | %.2f | %.4g | %.4g | %.4g | %.4g |\n",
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
      }
      std::cout << table.str() << std::flush;
      if (!json_path.empty()) {
        WriteFileAtomically(json_path, [&](std::ostream& out) { out << report.dump(2) << "\n"; }, /*binary=*/false);
      }
      return EXIT_SUCCESS;
    }
    LOG_INFO << "bench_mvs: " << num_threads << " threads, " << (reference ? "reference" : "optimised")
             << " paths, " << (system_allocator ? "system" : "caching") << " CPU allocator, oneDNN " << (at::hasMKLDNN() ? "available" : "absent");
    std::ostringstream table;
    table << "| views x H x W | iters | total s | features | cost volume | regularisation | GRU iteration | "
             "upsampling | peak RSS MiB |\n|---|---|---|---|---|---|---|---|---|\n";
    for (const Input& in : inputs) {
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
      for (int r = 0; r < repeats; ++r) {
        net->forward(images, proj, depth_min, depth_max);
        const mvs::IGEVMVSTimings& t = net->timings();
        total.push_back(t.total);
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
                 << ": " << t.total << " s wall, " << c.total << " s CPU";
      }
      const double peak = ReadStatusMiB("VmHWM");
      char line[512];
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
    std::cout << table.str() << std::flush;
    if (!json_path.empty()) {
      WriteFileAtomically(json_path, [&](std::ostream& out) { out << report.dump(2) << "\n"; }, /*binary=*/false);
    }
    return EXIT_SUCCESS;
  });
}
