// igev_bench_fusion: peak memory and time of depth-map fusion against the number of views.
//
//   igev_bench_fusion [--views 50,100,250,500] [--width 160 --height 128] [--dir /tmp/x] [--mode dynamic]
//
// Builds an analytic scene (a checker-textured ground plane z = 0 with spheres on it) seen by up to
// max(views) cameras on stacked rings around it, and writes each view's exact z-depth (with 0.1 %
// multiplicative noise, so that the consistency filter has something to reject) as PFM, its colour
// image as PNG, and its 10 nearest cameras as sources. Then, for each count N, a fresh child
// process (this program, re-executed) fuses the first N views with fusion::RunFusion; the parent
// reads the child's peak resident set (wait4's ru_maxrss, so the scene generation is not counted)
// and its wall time. Prints a table and a JSON line per count; exit status 1 if a child failed or
// any peak exceeds --max-rss-mib (4096 by default).
#include <CLI/CLI.hpp>

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include "apps/app_util.h"
#include "apps/bench_util.h"
#include "fusion/fusion.h"
#include "io/base/check.h"
#include "io/base/file_util.h"
#include "io/base/logging.h"
#include "io/depth_io.h"
#include "io/image_io.h"
#include "synthetic/fusion_bench_scene.h"

namespace {

using namespace igev;

// Sources per reference view (the dynamic filter's maximum), from sources.txt's nearest centres.
constexpr int kSourcesPerView = 10;

// The first `num_views` views of the generated scene as a fusion input (sources among them only).
fusion::FusionInput LoadInput(const std::string& dir, int num_views, int width, int height, int num_sources) {
  fusion::FusionInput input;
  std::ifstream cams(JoinPath(dir, "cams.txt"));
  std::ifstream pairs(JoinPath(dir, "sources.txt"));
  std::string line;
  for (int i = 0; i < num_views; ++i) {
    fusion::FusionView view;
    THROW_CHECK(static_cast<bool>(std::getline(cams, line))) << "cams.txt has fewer than " << num_views << " views";
    std::istringstream cam_line(line);
    cam_line >> view.id;
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) cam_line >> view.camera.intrinsic(r, c);
    for (int r = 0; r < 4; ++r)
      for (int c = 0; c < 4; ++c) cam_line >> view.camera.extrinsic(r, c);
    view.camera.depth_tokens = {0.5, 10.0};
    THROW_CHECK(static_cast<bool>(std::getline(pairs, line)));
    std::istringstream pair_line(line);
    int id, src;
    pair_line >> id;
    while (pair_line >> src && static_cast<int>(view.source_ids.size()) < num_sources) {
      if (src < num_views) view.source_ids.push_back(src);
    }
    char name[32];
    std::snprintf(name, sizeof(name), "%08d", i);
    view.name = name;
    view.image_path = JoinPath(dir, std::string("images/") + name + ".png");
    view.depth_path = JoinPath(dir, std::string("depth/") + name + ".pfm");
    view.camera_width = width;
    view.camera_height = height;
    input.views.push_back(std::move(view));
  }
  return input;
}

struct RunResult {
  int num_views = 0;
  bool ok = false;
  double wall_seconds = 0;
  double fusion_seconds = 0;
  int64_t points = 0;
  double peak_rss_mib = 0;
};

}  // namespace

int main(int argc, char** argv) {
  synthetic::FusionBenchSceneOptions scene;
  std::string views_list = "50,100,250,500";
  std::string mode = "dynamic";
  int child_views = 0;
  int threads = 0;
  double max_rss_mib = 4096;
  bool keep = false;

  CLI::App app{"Fusion memory/time benchmark on an analytic scene of many views"};
  app.add_option("--views", views_list, "Comma-separated view counts to fuse");
  app.add_option("--width", scene.width, "Depth-map width")->check(CLI::Range(16, 4096));
  app.add_option("--height", scene.height, "Depth-map height")->check(CLI::Range(16, 4096));
  app.add_option("--dir", scene.dir, "Scene folder (default: a fresh temporary folder, removed at the end)");
  app.add_option("--mode", mode, "dynamic | fixed")->check(CLI::IsMember({"dynamic", "fixed"}));
  app.add_option("--threads", threads, "Fusion threads (0: all cores)");
  app.add_option("--max-rss-mib", max_rss_mib, "Fail if a child's peak resident set exceeds this");
  app.add_flag("--keep", keep, "Keep the scene folder");
  app.add_option("--child", child_views, "(internal) fuse this many views of --dir and exit");
  CLI11_PARSE(app, argc, argv);

  return igev::apps::RunReportingErrors("igev_bench_fusion", [&] {
    fusion::FusionOptions options;
    options.mode = fusion::ParseFusionMode(mode);
    options.num_threads = threads;
    if (child_views > 0) {
      SetLogLevel(LogLevel::kWarning);
      const fusion::FusionInput input = LoadInput(scene.dir, child_views, scene.width, scene.height, kSourcesPerView);
      const std::string out = JoinPath(scene.dir, "out_" + std::to_string(child_views));
      const auto start = std::chrono::steady_clock::now();
      const fusion::FusionSummary summary = fusion::RunFusion(input, options, out);
      const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
      const std::string result_path = JoinPath(scene.dir, "result_" + std::to_string(child_views) + ".txt");
      std::ofstream result(result_path);
      result << summary.num_points << ' ' << seconds << '\n';
      result.close();
      std::filesystem::remove_all(out);  // the clouds of 500 views take space, not needed
      THROW_CHECK(result.good()) << result_path << ": could not write the child's result";
      return 0;
    }

    std::vector<int> counts;
    {
      std::stringstream list(views_list);
      std::string item;
      while (std::getline(list, item, ',')) counts.push_back(std::stoi(item));
      THROW_CHECK(!counts.empty());
      for (int c : counts) THROW_CHECK(c >= 2) << "view counts must be >= 2";
    }
    const bool temporary = scene.dir.empty();
    if (temporary) {
      scene.dir = (std::filesystem::temp_directory_path() / ("igev_bench_fusion_" + std::to_string(getpid()))).string();
    }
    scene.num_views = *std::max_element(counts.begin(), counts.end());
    LOG_INFO << "Generating " << scene.num_views << " views of " << scene.width << "x" << scene.height << " in "
             << scene.dir;
    const auto gen_start = std::chrono::steady_clock::now();
    synthetic::GenerateFusionBenchScene(scene);
    LOG_INFO << "Scene written in "
             << std::chrono::duration<double>(std::chrono::steady_clock::now() - gen_start).count() << " s";

    std::vector<RunResult> results;
    for (int count : counts) {
      RunResult r;
      r.num_views = count;
      const std::string views = std::to_string(count), w = std::to_string(scene.width),
                        h = std::to_string(scene.height), t = std::to_string(threads);
      const apps::ChildUsage usage = apps::RunSelfAsChild(
          {argv[0], "--child", views, "--dir", scene.dir, "--width", w, "--height", h, "--mode", mode, "--threads", t});
      r.wall_seconds = usage.wall_seconds;
      r.peak_rss_mib = usage.peak_rss_mib;
      r.ok = usage.status == 0;
      std::ifstream result(JoinPath(scene.dir, "result_" + std::to_string(count) + ".txt"));
      if (!(result >> r.points >> r.fusion_seconds)) r.ok = false;
      results.push_back(r);
      std::printf("{\"views\": %d, \"ok\": %s, \"points\": %lld, \"fusion_s\": %.3f, \"wall_s\": %.3f, "
                  "\"peak_rss_mib\": %.1f}\n",
                  r.num_views, r.ok ? "true" : "false", static_cast<long long>(r.points), r.fusion_seconds,
                  r.wall_seconds, r.peak_rss_mib);
      std::fflush(stdout);
    }

    bool failed = false;
    std::printf("\n%8s %12s %10s %12s %12s %14s\n", "views", "points", "fusion_s", "s/view", "peak_MiB", "MiB/100views");
    for (const RunResult& r : results) {
      std::printf("%8d %12lld %10.2f %12.4f %12.1f %14.1f%s\n", r.num_views, static_cast<long long>(r.points),
                  r.fusion_seconds, r.fusion_seconds / r.num_views, r.peak_rss_mib, 100.0 * r.peak_rss_mib / r.num_views,
                  r.ok ? "" : "  FAILED");
      if (!r.ok || r.peak_rss_mib > max_rss_mib) failed = true;
    }
    if (results.size() >= 2) {
      // Linearity: the growth per view between the smallest and the largest count.
      const RunResult& a = results.front();
      const RunResult& b = results.back();
      if (b.num_views != a.num_views) {
        std::printf("\nbetween %d and %d views: %.2f ms and %.3f MiB per additional view\n", a.num_views, b.num_views,
                    1000.0 * (b.fusion_seconds - a.fusion_seconds) / (b.num_views - a.num_views),
                    (b.peak_rss_mib - a.peak_rss_mib) / (b.num_views - a.num_views));
      }
    }
    if (temporary && !keep) std::filesystem::remove_all(scene.dir);
    if (failed) std::fprintf(stderr, "bench_fusion: a run failed or exceeded %.0f MiB\n", max_rss_mib);
    return failed ? 1 : 0;
  });
}
