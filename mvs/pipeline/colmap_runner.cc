#include "mvs/pipeline/colmap_runner.h"

#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <deque>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "io/base/check.h"
#include "io/base/file_util.h"
#include "io/base/logging.h"
#include "io/base/progress.h"
#include "io/colmap_model.h"

extern char** environ;

namespace igev::mvs {
namespace fs = std::filesystem;
namespace {

std::string LogTail(const std::string& log_path, int lines) {
  std::ifstream in(log_path);
  std::deque<std::string> tail;
  std::string line;
  while (std::getline(in, line)) {
    tail.push_back(line);
    if (static_cast<int>(tail.size()) > lines) tail.pop_front();
  }
  std::string out;
  for (const std::string& l : tail) out += "    " + l + "\n";
  return out;
}

// Number of registered images of a mapper model folder (0 if unreadable).
size_t RegisteredImages(const std::string& model_dir) {
  try {
    return io::ReadSparseModel(model_dir).images.size();
  } catch (const std::exception&) {
    return 0;
  }
}

}  // namespace

bool ColmapOptions::Check() const {
  return !colmap_binary.empty() && (matcher == "exhaustive" || matcher == "sequential") && sift_max_image_size > 0 &&
         sift_max_num_features > 0 && !camera_model.empty();
}

int RunProcess(const std::vector<std::string>& argv, const std::string& log_path) {
  THROW_CHECK(!argv.empty());
  std::vector<char*> args;
  for (const std::string& a : argv) args.push_back(const_cast<char*>(a.c_str()));
  args.push_back(nullptr);

  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, STDOUT_FILENO, log_path.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
  posix_spawn_file_actions_adddup2(&actions, STDOUT_FILENO, STDERR_FILENO);
  posix_spawn_file_actions_addopen(&actions, STDIN_FILENO, "/dev/null", O_RDONLY, 0);
  pid_t pid = 0;
  const int rc = posix_spawnp(&pid, args[0], &actions, nullptr, args.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  if (rc != 0) {
    throw Error("cannot start '" + argv[0] + "': " + std::strerror(rc) + " (is it installed and on PATH?)");
  }
  int status = 0;
  while (waitpid(pid, &status, 0) < 0) {
    if (errno != EINTR) throw Error("waitpid failed for '" + argv[0] + "'");
  }
  if (WIFEXITED(status)) return WEXITSTATUS(status);
  if (WIFSIGNALED(status)) return 128 + WTERMSIG(status);
  return 1;
}

bool ColmapAvailable(const std::string& colmap_binary) {
  try {
    return RunProcess({colmap_binary, "help"}, "/dev/null") == 0;
  } catch (const std::exception&) {
    return false;
  }
}

std::string RunColmapSparse(const std::string& image_dir, const std::string& workspace, const ColmapOptions& options) {
  THROW_CHECK(options.Check()) << "invalid COLMAP options";
  if (!DirExists(image_dir)) THROW_DATA_ERROR(image_dir) << "image folder does not exist";
  {
    std::error_code ec;
    if (fs::exists(JoinPath(workspace, "images")) &&
        fs::equivalent(fs::path(image_dir), fs::path(JoinPath(workspace, "images")), ec)) {
      THROW_DATA_ERROR(image_dir) << "the input images must not be the workspace's images/ folder, which "
                                     "image_undistorter overwrites; put them elsewhere (e.g. <workspace>/input)";
    }
  }
  const std::string logs = JoinPath(workspace, "logs");
  const std::string distorted = JoinPath(workspace, "sparse_distorted");
  const std::string database = JoinPath(distorted, "database.db");
  CreateDirs(logs);
  CreateDirs(distorted);
  const std::string threads = std::to_string(options.num_threads);

  struct Step {
    std::string name;
    std::vector<std::string> argv;
  };
  std::vector<Step> steps;
  steps.push_back({"feature_extractor",
                   {options.colmap_binary, "feature_extractor", "--database_path", database, "--image_path", image_dir,
                    "--ImageReader.camera_model", options.camera_model, "--ImageReader.single_camera",
                    options.single_camera ? "1" : "0", "--SiftExtraction.use_gpu", "0", "--SiftExtraction.num_threads",
                    threads, "--SiftExtraction.max_image_size", std::to_string(options.sift_max_image_size),
                    "--SiftExtraction.max_num_features", std::to_string(options.sift_max_num_features)}});
  steps.push_back({options.matcher + "_matcher",
                   {options.colmap_binary, options.matcher + "_matcher", "--database_path", database,
                    "--SiftMatching.use_gpu", "0", "--SiftMatching.num_threads", threads}});
  steps.push_back({"mapper",
                   {options.colmap_binary, "mapper", "--database_path", database, "--image_path", image_dir,
                    "--output_path", distorted, "--Mapper.num_threads", threads}});

  Timer total;
  for (size_t i = 0; i < steps.size() + 1; ++i) {
    const bool undistort = i == steps.size();
    const std::string name = undistort ? "image_undistorter" : steps[i].name;
    const std::string marker = JoinPath(logs, "colmap_" + name + ".done");
    const std::string log_path = JoinPath(logs, "colmap_" + name + ".log");
    if (!options.overwrite && FileExists(marker)) {
      LOG_INFO << "COLMAP " << name << ": already done (" << marker << "), skipping";
      continue;
    }
    if (options.overwrite || i == 0) {
      // A fresh feature extraction needs a fresh database (COLMAP would append to a stale one).
      if (i == 0) fs::remove(database);
    }
    std::vector<std::string> argv;
    if (undistort) {
      // Pick the model with the most registered images (the mapper may split a scene).
      std::string best;
      size_t best_count = 0;
      for (const auto& entry : fs::directory_iterator(distorted)) {
        if (!entry.is_directory()) continue;
        const size_t count = RegisteredImages(entry.path().string());
        if (count > best_count) {
          best_count = count;
          best = entry.path().string();
        }
      }
      if (best.empty()) {
        throw Error("COLMAP mapper registered no images from " + image_dir + " (see " +
                    JoinPath(logs, "colmap_mapper.log") + "): too few matches; try more overlapping images or the "
                    "exhaustive matcher");
      }
      LOG_INFO << "COLMAP model " << best << ": " << best_count << " registered images";
      argv = {options.colmap_binary, "image_undistorter", "--image_path", image_dir, "--input_path", best,
              "--output_path", workspace, "--output_type", "COLMAP", "--max_image_size",
              std::to_string(options.undistort_max_image_size)};
    } else {
      argv = steps[i].argv;
    }
    LOG_INFO << "COLMAP " << name << " (log: " << log_path << ")";
    Timer step_timer;
    fs::remove(log_path);
    const int rc = RunProcess(argv, log_path);
    if (rc != 0) {
      throw Error("COLMAP " + name + " failed with exit code " + std::to_string(rc) + "; last lines of " + log_path +
                  ":\n" + LogTail(log_path, 15));
    }
    LOG_INFO << "COLMAP " << name << " done in " << FormatDuration(step_timer.ElapsedSeconds());
    WriteFileAtomically(marker, [](std::ostream& out) { out << "ok\n"; }, false);
  }
  LOG_INFO << "COLMAP sparse reconstruction finished in " << FormatDuration(total.ElapsedSeconds());
  return JoinPath(workspace, "sparse");
}

}  // namespace igev::mvs
