// bench_mvs: speed and memory of the IGEV-MVS network on synthetic inputs.
//
//   bench_mvs [--sizes 5x512x640,5x1152x1600] [--iters 32] [--repeats 3] [--warmup 1]
//             [--threads 0] [--weights W] [--reference] [--json out.json]
//
// For every size (views × height × width): median wall time of the whole forward (test mode,
// inference mode, float32, batch 1) and of each stage (features, cost volume, regularisation,
// GRU iteration (median over the iterations of the median run), upsampling), and the peak resident
// memory of the process during the timed runs (VmHWM after resetting it through
// /proc/self/clear_refs). Process CPU seconds (all threads) are reported beside the wall times:
// on a machine shared with other jobs they show the work done, which wall time does not. --reference runs the paths that follow the Python ops one to one
// (NCHW, grid_sample warping of the whole volume, unfused GRU) to show what the speed-ups buy.
// The inputs are random images and a DTU-like rig (depth 425–935, 5 views on a 120-unit arc).
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>
#include <torch/torch.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include "io/base/check.h"
#include "io/base/file_util.h"
#include "io/base/logging.h"
#include "mvs/igev_mvs.h"
#include "stereo/core/cpu_allocator.h"
#include "stereo/core/runtime.h"
#include "stereo/core/state_dict.h"

namespace {

using namespace igev;

double Median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

// Resident-set figures of this process from /proc/self/status, in MiB (0 where unavailable).
double ReadStatusMiB(const std::string& key) {
  std::ifstream in("/proc/self/status");
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind(key + ":", 0) == 0) {
      std::istringstream s(line.substr(key.size() + 1));
      double kb = 0;
      s >> kb;
      return kb / 1024.0;
    }
  }
  return 0;
}

// Resets VmHWM to the current RSS (Linux >= 4.0); false where not permitted.
bool ResetPeakRss() {
  std::ofstream out("/proc/self/clear_refs");
  if (!out) return false;
  out << "5";
  return static_cast<bool>(out.flush());
}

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
  app.add_flag("--system-allocator", system_allocator, "Keep LibTorch's default CPU allocator (no block caching)");
  app.add_option("--json", json_path, "Also write the results as JSON here");
  CLI11_PARSE(app, argc, argv);
  try {
    const std::vector<Size> sizes = ParseSizes(sizes_text);
    const int num_threads = core::SetNumThreads(threads);
    if (!system_allocator) core::EnableCachingCpuAllocator();
    torch::manual_seed(0);
    mvs::IGEVMVSOptions options;
    options.iterations = iters;
    if (reference) {
      options.channels_last = false;
      options.fused_gru = false;
      options.cost_volume = mvs::CostVolumeMode::kReference;
    }
    mvs::IGEVMVS net(options);
    if (!weights.empty()) core::LoadStateDictStrict(*net, core::LoadCheckpoint(weights, "module."), weights);
    net->eval();
    net->set_timing(true);
    torch::InferenceMode inference;
    LOG_INFO << "bench_mvs: " << num_threads << " threads, " << (reference ? "reference" : "optimised")
             << " paths, " << (system_allocator ? "system" : "caching") << " CPU allocator, oneDNN " << (at::hasMKLDNN() ? "available" : "absent");
    nlohmann::json report = nlohmann::json::array();
    std::ostringstream table;
    table << "| views x H x W | iters | total s | features | cost volume | regularisation | GRU iteration | "
             "upsampling | peak RSS MiB |\n|---|---|---|---|---|---|---|---|---|\n";
    for (const Size& size : sizes) {
      const torch::Tensor images = torch::rand({1, size.views, 3, size.height, size.width}) * 2 - 1;
      const torch::Tensor proj = SyntheticProjections(size.views, size.height, size.width);
      const torch::Tensor depth_min = torch::tensor({425.f}), depth_max = torch::tensor({935.f});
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
  } catch (const std::exception& e) {
    std::cerr << "bench_mvs: error: " << e.what() << std::endl;
    return EXIT_FAILURE;
  }
  return EXIT_SUCCESS;
}
