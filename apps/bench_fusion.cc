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

#include <sys/resource.h>
#include <sys/wait.h>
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
#include "fusion/fusion.h"
#include "io/base/check.h"
#include "io/base/file_util.h"
#include "io/base/logging.h"
#include "io/depth_io.h"
#include "io/image_io.h"

namespace {

using namespace igev;

struct Sphere {
  Eigen::Vector3d center;
  double radius;
  Eigen::Vector3d color;
};

const std::vector<Sphere>& Spheres() {
  static const std::vector<Sphere> spheres = {
      {{0, 0, 0.5}, 0.5, {0.9, 0.3, 0.2}},
      {{0.9, 0.4, 0.3}, 0.3, {0.2, 0.7, 0.3}},
      {{-0.7, -0.8, 0.35}, 0.35, {0.2, 0.3, 0.9}},
      {{-0.6, 0.9, 0.2}, 0.2, {0.8, 0.8, 0.2}},
  };
  return spheres;
}

// World-to-camera transform of a camera at `eye` looking at `target` (x right, y down, z forward).
Eigen::Matrix4d LookAt(const Eigen::Vector3d& eye, const Eigen::Vector3d& target) {
  const Eigen::Vector3d z = (target - eye).normalized();
  const Eigen::Vector3d x = z.cross(Eigen::Vector3d::UnitZ()).normalized();
  const Eigen::Vector3d y = z.cross(x);
  Eigen::Matrix3d R;
  R.row(0) = x.transpose();
  R.row(1) = y.transpose();
  R.row(2) = z.transpose();
  Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
  T.topLeftCorner<3, 3>() = R;
  T.topRightCorner<3, 1>() = -R * eye;
  return T;
}

// Nearest hit of the ray o + s d (s > 0) with the plane and the spheres: distance and colour.
bool Trace(const Eigen::Vector3d& o, const Eigen::Vector3d& d, double* s_hit, Eigen::Vector3d* color) {
  double best = std::numeric_limits<double>::infinity();
  if (d.z() < -1e-9) {
    const double s = -o.z() / d.z();
    const Eigen::Vector3d p = o + s * d;
    if (s > 0 && std::abs(p.x()) < 4 && std::abs(p.y()) < 4) {
      best = s;
      // Checker texture with a smooth gradient, so colours vary everywhere.
      const int checker = (static_cast<int>(std::floor(p.x() * 4)) + static_cast<int>(std::floor(p.y() * 4))) & 1;
      *color = Eigen::Vector3d(0.3 + 0.5 * checker, 0.4 + 0.05 * p.x(), 0.5 + 0.05 * p.y());
    }
  }
  for (const Sphere& sphere : Spheres()) {
    const Eigen::Vector3d oc = o - sphere.center;
    const double b = oc.dot(d);
    const double c = oc.squaredNorm() - sphere.radius * sphere.radius;
    const double disc = b * b - c;
    if (disc < 0) continue;
    const double s = -b - std::sqrt(disc);
    if (s > 1e-6 && s < best) {
      best = s;
      const Eigen::Vector3d n = (o + s * d - sphere.center) / sphere.radius;
      *color = sphere.color * (0.6 + 0.4 * std::max(0.0, n.z()));
    }
  }
  *s_hit = best;
  return std::isfinite(best);
}

struct SceneOptions {
  std::string dir;
  int num_views = 500;
  int width = 160;
  int height = 128;
  int num_sources = 10;
};

// Writes images/, depth/ and the camera list cams.txt (one view per line: id, K, extrinsic, sources).
void GenerateScene(const SceneOptions& options) {
  CreateDirs(JoinPath(options.dir, "images"));
  CreateDirs(JoinPath(options.dir, "depth"));
  const int n = options.num_views;
  const int rings = 5;
  const double f = 0.9 * options.width;
  Eigen::Matrix3d K;
  K << f, 0, (options.width - 1) / 2.0, 0, f, (options.height - 1) / 2.0, 0, 0, 1;
  std::vector<Eigen::Matrix4d> poses(n);
  std::vector<Eigen::Vector3d> centers(n);
  for (int i = 0; i < n; ++i) {
    // Golden-angle azimuths and interleaved rings: the first N views of any N cover the whole ring
    // evenly, so every count fuses the same scene, only more densely.
    const int ring = i % rings;
    const double azimuth = i * M_PI * (3.0 - std::sqrt(5.0));
    const double elevation = (25.0 + 8.0 * ring) * M_PI / 180.0;
    const double radius = 3.5;
    centers[i] = Eigen::Vector3d(radius * std::cos(elevation) * std::cos(azimuth),
                                 radius * std::cos(elevation) * std::sin(azimuth), radius * std::sin(elevation));
    poses[i] = LookAt(centers[i], Eigen::Vector3d(0, 0, 0.3));
  }
  std::ofstream cams(JoinPath(options.dir, "cams.txt"));
  cams.precision(17);
  std::mt19937 rng(1234);
  std::normal_distribution<float> noise(0.0f, 0.001f);
  for (int i = 0; i < n; ++i) {
    const Eigen::Matrix3d R = poses[i].topLeftCorner<3, 3>();
    cv::Mat depth(options.height, options.width, CV_32FC1, cv::Scalar(0));
    cv::Mat image(options.height, options.width, CV_8UC3, cv::Scalar(0, 0, 0));
    for (int row = 0; row < options.height; ++row) {
      for (int col = 0; col < options.width; ++col) {
        const Eigen::Vector3d ray_cam((col - K(0, 2)) / f, (row - K(1, 2)) / f, 1.0);
        const Eigen::Vector3d d = (R.transpose() * ray_cam).normalized();
        double s;
        Eigen::Vector3d color;
        if (!Trace(centers[i], d, &s, &color)) continue;
        const double z = (R * (s * d)).z();  // z-depth in the camera frame
        depth.at<float>(row, col) = static_cast<float>(z) * (1.0f + noise(rng));
        for (int c = 0; c < 3; ++c) {
          image.at<cv::Vec3b>(row, col)[c] = static_cast<uint8_t>(std::clamp(color[c] * 255.0, 0.0, 255.0));
        }
      }
    }
    char name[32];
    std::snprintf(name, sizeof(name), "%08d", i);
    io::WritePfm(JoinPath(options.dir, std::string("depth/") + name + ".pfm"), depth);
    io::WriteImageRgb(JoinPath(options.dir, std::string("images/") + name + ".png"), image);
    cams << i;
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) cams << ' ' << K(r, c);
    for (int r = 0; r < 4; ++r)
      for (int c = 0; c < 4; ++c) cams << ' ' << poses[i](r, c);
    cams << '\n';
  }
  // Sources: the nearest camera centres among ALL views; a child fusing N views keeps those < N.
  std::ofstream pairs(JoinPath(options.dir, "sources.txt"));
  for (int i = 0; i < n; ++i) {
    std::vector<std::pair<double, int>> by_distance;
    for (int j = 0; j < n; ++j) {
      if (j != i) by_distance.emplace_back((centers[i] - centers[j]).norm(), j);
    }
    std::sort(by_distance.begin(), by_distance.end());
    pairs << i;
    for (size_t k = 0; k < by_distance.size() && k < 40; ++k) pairs << ' ' << by_distance[k].second;
    pairs << '\n';
  }
  THROW_CHECK(cams.good() && pairs.good()) << "cannot write the scene in " << options.dir;
}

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

struct ChildResult {
  int num_views = 0;
  bool ok = false;
  double wall_seconds = 0;
  double fusion_seconds = 0;
  int64_t points = 0;
  double peak_rss_mib = 0;
};

}  // namespace

int main(int argc, char** argv) {
  SceneOptions scene;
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
      const fusion::FusionInput input = LoadInput(scene.dir, child_views, scene.width, scene.height, scene.num_sources);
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
    GenerateScene(scene);
    LOG_INFO << "Scene written in "
             << std::chrono::duration<double>(std::chrono::steady_clock::now() - gen_start).count() << " s";

    std::vector<ChildResult> results;
    for (int count : counts) {
      ChildResult r;
      r.num_views = count;
      const auto start = std::chrono::steady_clock::now();
      const pid_t pid = fork();
      THROW_CHECK(pid >= 0) << "fork failed";
      if (pid == 0) {
        const std::string views = std::to_string(count), w = std::to_string(scene.width),
                          h = std::to_string(scene.height), t = std::to_string(threads);
        execl("/proc/self/exe", argv[0], "--child", views.c_str(), "--dir", scene.dir.c_str(), "--width", w.c_str(),
              "--height", h.c_str(), "--mode", mode.c_str(), "--threads", t.c_str(), static_cast<char*>(nullptr));
        _exit(127);
      }
      int status = 0;
      struct rusage usage {};
      THROW_CHECK(wait4(pid, &status, 0, &usage) == pid);
      r.wall_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
      r.peak_rss_mib = usage.ru_maxrss / 1024.0;  // kilobytes on Linux
      r.ok = WIFEXITED(status) && WEXITSTATUS(status) == 0;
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
    for (const ChildResult& r : results) {
      std::printf("%8d %12lld %10.2f %12.4f %12.1f %14.1f%s\n", r.num_views, static_cast<long long>(r.points),
                  r.fusion_seconds, r.fusion_seconds / r.num_views, r.peak_rss_mib, 100.0 * r.peak_rss_mib / r.num_views,
                  r.ok ? "" : "  FAILED");
      if (!r.ok || r.peak_rss_mib > max_rss_mib) failed = true;
    }
    if (results.size() >= 2) {
      // Linearity: the growth per view between the smallest and the largest count.
      const ChildResult& a = results.front();
      const ChildResult& b = results.back();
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
