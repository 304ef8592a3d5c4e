// igev_bench_dtu_eval: speed and memory of the DTU evaluation on a synthetic scan of DTU size
// (default 3 M ground-truth points, 10 M prediction points). It writes the scan in the DTU layout
// (Points/stl, ObsMask/ObsMask1_10.mat, ObsMask/Plane1.mat, pred/bench001_l3.ply), then runs the
// complete evaluation (reading, thinning, masks, both distance sets, tables, error clouds) `--runs`
// times, each in a fresh child process so that its peak RSS (getrusage of the child) is its own.
// Prints each run and the median wall time and peak RSS.
//
//   igev_bench_dtu_eval [--gt-points 3000000] [--pred-points 10000000] [--runs 3] [--dir /tmp/x]
//
// The scene: a height field z = 600 + 20 sin(x/30) cos(y/25) over [-150, 150]^2 mm; the STL points
// are a jittered grid on it; the prediction is 40 overlapping "views" (row-major pixel grids over
// 160 mm squares, 0.15 mm depth noise) plus 2% outliers; the mask observes voxels within 5 mm of
// the surface with x <= 140 mm; the plane keeps z < 615 mm.
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <random>
#include <string>
#include <vector>

#include "apps/app_util.h"
#include "apps/bench_util.h"
#include "eval/dtu_eval_run.h"
#include "eval/mat_reader.h"
#include "io/base/check.h"
#include "io/base/file_util.h"
#include "io/base/logging.h"
#include "io/base/progress.h"
#include "io/point_cloud.h"

namespace {

using igev::JoinPath;
using igev::apps::Median;

double Surface(double x, double y) { return 600 + 20 * std::sin(x / 30) * std::cos(y / 25); }

void Generate(const std::string& dir, size_t gt_points, size_t pred_points) {
  igev::Timer timer;
  std::mt19937_64 rng(12345);
  std::uniform_real_distribution<double> unit(0, 1);
  std::normal_distribution<double> noise(0, 0.15);
  const double half = 150;

  igev::io::PointCloud stl;
  const size_t side = static_cast<size_t>(std::ceil(std::sqrt(static_cast<double>(gt_points))));
  const double step = 2 * half / static_cast<double>(side);
  stl.points.reserve(gt_points);
  for (size_t i = 0; i < side && stl.points.size() < gt_points; ++i) {
    for (size_t j = 0; j < side && stl.points.size() < gt_points; ++j) {
      const double x = -half + (i + unit(rng)) * step;
      const double y = -half + (j + unit(rng)) * step;
      stl.points.emplace_back(static_cast<float>(x), static_cast<float>(y), static_cast<float>(Surface(x, y)));
    }
  }
  igev::CreateDirs(JoinPath(dir, "gt/Points/stl"));
  igev::CreateDirs(JoinPath(dir, "gt/ObsMask"));
  igev::CreateDirs(JoinPath(dir, "pred"));
  igev::io::WritePointCloudPly(igev::eval::DtuStlPath(JoinPath(dir, "gt"), 1), stl);
  std::vector<Eigen::Vector3f>().swap(stl.points);

  igev::eval::DtuObsMask obs;
  obs.bb_min = Eigen::Vector3d(-160, -160, 570);
  obs.bb_max = Eigen::Vector3d(160, 160, 630);
  obs.res = 1;
  obs.dims = Eigen::Vector3i(321, 321, 61);
  obs.mask.assign(static_cast<size_t>(obs.dims.prod()), 0);
  for (int k = 0; k < obs.dims[2]; ++k) {
    for (int j = 0; j < obs.dims[1]; ++j) {
      for (int i = 0; i < obs.dims[0]; ++i) {
        const Eigen::Vector3d x = obs.bb_min + obs.res * Eigen::Vector3d(i, j, k);
        const bool near = std::abs(x[2] - Surface(x[0], x[1])) < 5;
        obs.mask[i + obs.dims[0] * (j + obs.dims[1] * static_cast<size_t>(k))] = near && x[0] <= 140;
      }
    }
  }
  igev::eval::WriteDtuObsMask(igev::eval::DtuObsMaskPath(JoinPath(dir, "gt"), 1), obs);
  igev::eval::WriteDtuPlane(igev::eval::DtuPlanePath(JoinPath(dir, "gt"), 1), Eigen::Vector4d(0, 0, -1, 615));

  igev::io::PointCloud pred;
  pred.points.reserve(pred_points);
  const size_t outliers = pred_points / 50;
  const int views = 40;
  const size_t per_view = (pred_points - outliers) / views;
  const double view_half = 80;
  const size_t view_side = static_cast<size_t>(std::ceil(std::sqrt(static_cast<double>(per_view))));
  const double pixel = 2 * view_half / static_cast<double>(view_side);
  for (int v = 0; v < views; ++v) {
    const double cx = -half + view_half + unit(rng) * (2 * half - 2 * view_half);
    const double cy = -half + view_half + unit(rng) * (2 * half - 2 * view_half);
    size_t n = 0;
    for (size_t r = 0; r < view_side && n < per_view; ++r) {
      for (size_t c = 0; c < view_side && n < per_view; ++c, ++n) {
        const double x = cx - view_half + (c + 0.5) * pixel + 0.1 * noise(rng);
        const double y = cy - view_half + (r + 0.5) * pixel + 0.1 * noise(rng);
        pred.points.emplace_back(static_cast<float>(x), static_cast<float>(y),
                                 static_cast<float>(Surface(x, y) + noise(rng)));
      }
    }
  }
  while (pred.points.size() < pred_points) {
    pred.points.emplace_back(static_cast<float>(-250 + 500 * unit(rng)), static_cast<float>(-250 + 500 * unit(rng)),
                             static_cast<float>(500 + 200 * unit(rng)));
  }
  igev::io::WritePointCloudPly(JoinPath(dir, "pred/bench001_l3.ply"), pred);
  LOG_INFO << "generated " << gt_points << " STL points and " << pred.points.size() << " prediction points in "
           << dir << " (" << igev::FormatDuration(timer.ElapsedSeconds()) << ")";
}

igev::eval::DtuEvalRunOptions RunOptions(const std::string& dir, int run, int threads, bool clouds) {
  igev::eval::DtuEvalRunOptions options;
  options.gt_dir = JoinPath(dir, "gt");
  options.pred_dir = JoinPath(dir, "pred");
  options.method = "bench";
  options.scans = {1};
  options.out_dir = JoinPath(dir, "out" + std::to_string(run));
  options.write_error_clouds = clouds;
  options.eval.num_threads = threads;
  return options;
}

}  // namespace

int main(int argc, char** argv) {
  size_t gt_points = 3000000;
  size_t pred_points = 10000000;
  int runs = 3;
  int threads = 2;
  std::string dir;
  bool keep = false;
  bool no_clouds = false;
  std::string child_mode;
  int child_run = 0;

  CLI::App app{"Benchmark of the DTU evaluation on a synthetic DTU-size scan (median of runs, peak RSS)"};
  app.add_option("--gt-points", gt_points, "ground-truth (STL) points (default 3000000)");
  app.add_option("--pred-points", pred_points, "prediction points (default 10000000)");
  app.add_option("--runs", runs, "evaluation runs, each in a fresh process (default 3)")->check(CLI::PositiveNumber);
  app.add_option("--threads", threads, "evaluation threads (default 2)")->check(CLI::PositiveNumber);
  app.add_option("--dir", dir, "work folder (default: a new folder under the temp dir, removed at the end)");
  app.add_flag("--keep", keep, "keep the work folder");
  app.add_flag("--no-error-clouds", no_clouds, "do not write the error clouds");
  app.add_option("--child", child_mode, "internal: generate | evaluate")->group("");
  app.add_option("--child-run", child_run, "internal: run index")->group("");
  CLI11_PARSE(app, argc, argv);

  return igev::apps::RunReportingErrors("igev_bench_dtu_eval", [&] {
    if (child_mode == "generate") {
      Generate(dir, gt_points, pred_points);
      return EXIT_SUCCESS;
    }
    if (child_mode == "evaluate") {
      const igev::eval::DtuEvalReport report = igev::eval::RunDtuEval(RunOptions(dir, child_run, threads, !no_clouds));
      return report.num_failed == 0 ? EXIT_SUCCESS : 2;
    }
    THROW_CHECK(child_mode.empty()) << "unknown --child " << child_mode;

    const bool temp_dir = dir.empty();
    if (temp_dir) {
      dir = (std::filesystem::temp_directory_path() / ("igev_bench_dtu_" + std::to_string(::getpid()))).string();
    }
    igev::CreateDirs(dir);
    const std::vector<std::string> common = {argv[0], "--dir", dir, "--gt-points", std::to_string(gt_points),
                                             "--pred-points", std::to_string(pred_points), "--threads",
                                             std::to_string(threads)};
    std::vector<std::string> gen = common;
    gen.insert(gen.end(), {"--child", "generate"});
    const igev::apps::ChildUsage g = igev::apps::RunSelfAsChild(gen);
    THROW_CHECK_EQ(g.status, 0) << "generating the synthetic scan failed";

    std::vector<double> walls, cpus, rss;
    nlohmann::json first_scan;
    std::cout << "| run | wall s | CPU s | peak RSS MB | accuracy | completeness | n_down | n_in_obs |\n"
                 "|---:|---:|---:|---:|---:|---:|---:|---:|\n";
    for (int run = 1; run <= runs; ++run) {
      std::vector<std::string> eval = common;
      eval.insert(eval.end(), {"--child", "evaluate", "--child-run", std::to_string(run)});
      if (no_clouds) eval.push_back("--no-error-clouds");
      const igev::apps::ChildUsage r = igev::apps::RunSelfAsChild(eval);
      THROW_CHECK_EQ(r.status, 0) << "evaluation run " << run << " failed";
      const nlohmann::json report = nlohmann::json::parse(
          igev::ReadFileText(JoinPath(RunOptions(dir, run, threads, true).out_dir, "dtu_eval.json")));
      const nlohmann::json& scan = report["scans"][0];
      if (run == 1) first_scan = scan;
      // Deterministic order: every run must give the same figures.
      THROW_CHECK(scan["accuracy"] == first_scan["accuracy"] && scan["completeness"] == first_scan["completeness"])
          << "runs disagree";
      walls.push_back(r.wall_seconds);
      cpus.push_back(r.cpu_seconds);
      rss.push_back(r.peak_rss_mib);
      char line[256];
      std::snprintf(line, sizeof(line), "| %d | %.2f | %.2f | %.0f | %.6f | %.6f | %zu | %zu |\n", run,
                    r.wall_seconds, r.cpu_seconds, r.peak_rss_mib, scan["accuracy"].get<double>(), scan["completeness"].get<double>(),
                    scan["counts"]["n_down"].get<size_t>(), scan["counts"]["n_in_obs"].get<size_t>());
      std::cout << line << std::flush;
    }
    char summary[256];
    std::snprintf(summary, sizeof(summary),
                  "median of %d runs: %.2f s wall, %.2f s CPU, %.0f MB peak RSS (%zu STL + %zu prediction points, "
                  "%d threads%s)\n",
                  runs, Median(walls), Median(cpus), Median(rss), gt_points, pred_points, threads,
                  no_clouds ? ", no error clouds" : ", error clouds written");
    std::cout << summary;
    if (temp_dir && !keep) std::filesystem::remove_all(dir);
    return EXIT_SUCCESS;
  });
}
