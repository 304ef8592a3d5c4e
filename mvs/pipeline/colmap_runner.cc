#include "mvs/pipeline/colmap_runner.h"

#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cstring>
#include <deque>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <tuple>

#include "io/base/check.h"
#include "io/base/file_util.h"
#include "io/base/logging.h"
#include "io/base/progress.h"
#include "io/colmap_model.h"
#include "io/image_io.h"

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

std::string StepMarker(const std::string& logs, const std::string& name) {
  return JoinPath(logs, "colmap_" + name + ".done");
}
bool StepDone(const std::string& logs, const std::string& name) { return FileExists(StepMarker(logs, name)); }

// Runs one COLMAP step unless its marker says a previous run finished it; throws on failure.
// (--overwrite and a fresh extraction remove the markers, so every later step runs again.)
void RunColmapStep(const std::string& logs, const std::string& name, const std::vector<std::string>& argv) {
  const std::string marker = StepMarker(logs, name);
  const std::string log_path = JoinPath(logs, "colmap_" + name + ".log");
  if (FileExists(marker)) {
    LOG_INFO << "COLMAP " << name << ": already done (" << marker << "), skipping";
    return;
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

// The mapper model folders (0, 1, ...) under `dir`.
std::vector<std::string> ModelFolders(const std::string& dir) {
  std::vector<std::string> folders;
  if (!DirExists(dir)) return folders;
  for (const auto& entry : fs::directory_iterator(dir)) {
    const std::string name = entry.path().filename().string();
    if (entry.is_directory() && !name.empty() &&
        std::all_of(name.begin(), name.end(), [](unsigned char ch) { return std::isdigit(ch); })) {
      folders.push_back(entry.path().string());
    }
  }
  std::sort(folders.begin(), folders.end());
  return folders;
}

void WriteModelChoice(const std::string& path, const std::vector<SparseModelSummary>& candidates, int chosen) {
  nlohmann::json list = nlohmann::json::array();
  for (const SparseModelSummary& c : candidates) {
    list.push_back({{"path", c.path},
                    {"attempt", c.attempt},
                    {"registered_images", c.registered_images},
                    {"points", c.points},
                    {"mean_reprojection_error_px", c.mean_reprojection_error},
                    {"mean_track_length", c.mean_track_length}});
  }
  const nlohmann::json doc = {{"chosen", candidates[chosen].path},
                              {"rule", "most registered images, then most 3-D points, then lowest mean "
                                       "reprojection error"},
                              {"candidates", list}};
  WriteFileAtomically(path, [&](std::ostream& out) { out << doc.dump(2) << "\n"; }, false);
}

}  // namespace

bool ColmapOptions::Check() const {
  return !colmap_binary.empty() &&
         (matcher == "auto" || matcher == "exhaustive" || matcher == "sequential" || matcher == "vocab_tree") &&
         (mapper == "auto" || mapper == "incremental" || mapper == "hierarchical") && large_scene_images >= 1 &&
         hierarchical_leaf_images >= 2 && sift_max_image_size > 0 && sift_max_num_features > 0 &&
         !camera_model.empty() && sfm_attempts >= 1;
}

std::string ResolveMatcher(const ColmapOptions& options, int num_images) {
  if (options.matcher != "auto") return options.matcher;
  return num_images >= options.large_scene_images ? "vocab_tree" : "exhaustive";
}

std::string ResolveMapper(const ColmapOptions& options, int num_images) {
  if (options.mapper != "auto") return options.mapper;
  return num_images >= options.large_scene_images ? "hierarchical" : "incremental";
}

int CountImageFiles(const std::string& dir) {
  int count = 0;
  std::error_code ec;
  for (fs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
    count += io::IsImageFile(it->path().string()) ? 1 : 0;
  }
  return count;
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

SparseModelSummary SummarizeSparseModel(const std::string& model_dir, int attempt) {
  SparseModelSummary summary;
  summary.path = model_dir;
  summary.attempt = attempt;
  try {
    const io::SparseModel model = io::ReadSparseModel(model_dir);
    summary.registered_images = model.images.size();
    summary.points = model.points3D.size();
    double error = 0, track = 0;
    for (const auto& [id, point] : model.points3D) {
      error += point.error;
      track += static_cast<double>(point.track.size());
    }
    if (summary.points > 0) {
      summary.mean_reprojection_error = error / static_cast<double>(summary.points);
      summary.mean_track_length = track / static_cast<double>(summary.points);
    }
  } catch (const std::exception& e) {
    LOG_WARNING << "cannot read mapper model " << model_dir << ": " << e.what();
  }
  return summary;
}

int ChooseSparseModel(const std::vector<SparseModelSummary>& candidates) {
  int best = -1;
  for (int i = 0; i < static_cast<int>(candidates.size()); ++i) {
    const SparseModelSummary& c = candidates[i];
    if (c.registered_images == 0) continue;
    if (best < 0) {
      best = i;
      continue;
    }
    const SparseModelSummary& b = candidates[best];
    if (std::make_tuple(c.registered_images, c.points, -c.mean_reprojection_error) >
        std::make_tuple(b.registered_images, b.points, -b.mean_reprojection_error)) {
      best = i;
    }
  }
  return best;
}

namespace {

// The input images must not be the workspace's images/, which image_undistorter overwrites.
void CheckImageFolder(const std::string& image_dir, const std::string& workspace) {
  if (!DirExists(image_dir)) THROW_DATA_ERROR(image_dir) << "image folder does not exist";
  std::error_code ec;
  if (fs::exists(JoinPath(workspace, "images")) &&
      fs::equivalent(fs::path(image_dir), fs::path(JoinPath(workspace, "images")), ec)) {
    THROW_DATA_ERROR(image_dir) << "the input images must not be the workspace's images/ folder, which "
                                   "image_undistorter overwrites; put them elsewhere (e.g. <workspace>/input)";
  }
}

// One sparse reconstruction: its inputs, files and the steps chosen for the image count.
struct SparseRun {
  explicit SparseRun(const ColmapOptions& o) : options(o) {}
  const ColmapOptions& options;
  std::string image_dir, workspace, logs, distorted, database, vocab_tree, threads;
  std::string matcher, mapper_step;  // COLMAP command names
  bool hierarchical = false;
};

// Feature extraction, into a fresh database unless an earlier run finished it.
void ExtractFeatures(const SparseRun& run) {
  const ColmapOptions& options = run.options;
  if (options.overwrite || !StepDone(run.logs, "feature_extractor")) {
    // A fresh feature extraction needs a fresh database (COLMAP would append to a stale one), and
    // every step must run again on it: removing all markers makes them run.
    fs::remove(run.database);
    for (const auto& entry : fs::directory_iterator(run.logs)) {
      const std::string name = entry.path().filename().string();
      if (name.rfind("colmap_", 0) == 0 && entry.path().extension() == ".done") fs::remove(entry.path());
    }
  }
  RunColmapStep(run.logs, "feature_extractor",
                {options.colmap_binary, "feature_extractor", "--database_path", run.database, "--image_path",
                 run.image_dir, "--ImageReader.camera_model", options.camera_model, "--ImageReader.single_camera",
                 options.single_camera ? "1" : "0", "--SiftExtraction.use_gpu", "0", "--SiftExtraction.num_threads",
                 run.threads, "--SiftExtraction.max_image_size", std::to_string(options.sift_max_image_size),
                 "--SiftExtraction.max_num_features", std::to_string(options.sift_max_num_features)});
}

// The vocabulary tree, from the scene's own descriptors: about 32 per visual word (COLMAP's
// default of 65,536 words wants some 2 million descriptors, more than a small scene has).
void BuildVocabTree(const SparseRun& run, int num_images) {
  const int64_t descriptors = static_cast<int64_t>(num_images) * run.options.sift_max_num_features / 2;
  const int64_t words = std::clamp<int64_t>(descriptors / 32, 256, 65536);
  RunColmapStep(run.logs, "vocab_tree_builder",
                {run.options.colmap_binary, "vocab_tree_builder", "--database_path", run.database, "--vocab_tree_path",
                 run.vocab_tree, "--num_visual_words", std::to_string(words), "--branching",
                 std::to_string(std::min<int64_t>(256, words))});
}

// Matching and mapping of one attempt (of options.sfm_attempts, each into attempt_<k>/ when there
// are several); returns the summaries of the models it left.
std::vector<SparseModelSummary> MatchAndMap(const SparseRun& run, int attempt) {
  const ColmapOptions& options = run.options;
  const int attempts = options.sfm_attempts;
  const std::string suffix = attempts > 1 ? "_attempt_" + std::to_string(attempt) : "";
  const std::string dir = attempts > 1 ? JoinPath(run.distorted, "attempt_" + std::to_string(attempt)) : run.distorted;
  const std::string attempt_db = attempts > 1 ? JoinPath(dir, "database.db") : run.database;
  if (attempts > 1) {
    if (!StepDone(run.logs, run.matcher + suffix)) {
      fs::remove_all(dir);  // a fresh attempt: no models of an unfinished one
      CreateDirs(dir);
      // Each attempt matches its own copy of the features (copied under a temporary name).
      const std::string tmp = attempt_db + ".tmp";
      fs::copy_file(run.database, tmp, fs::copy_options::overwrite_existing);
      fs::rename(tmp, attempt_db);
    }
    LOG_INFO << "COLMAP matching + mapping, attempt " << attempt << " of " << attempts;
  }
  std::vector<std::string> match = {options.colmap_binary, run.matcher, "--database_path", attempt_db,
                                    "--SiftMatching.use_gpu", "0", "--SiftMatching.num_threads", run.threads};
  if (run.matcher == "vocab_tree_matcher") {
    match.insert(match.end(), {"--VocabTreeMatching.vocab_tree_path", run.vocab_tree});
  }
  RunColmapStep(run.logs, run.matcher + suffix, match);
  // A mapper that runs again must not leave models of an earlier run beside its own.
  if (!StepDone(run.logs, run.mapper_step + suffix)) {
    for (const std::string& model : ModelFolders(dir)) fs::remove_all(model);
  }
  std::vector<std::string> mapper = {options.colmap_binary, run.mapper_step, "--database_path", attempt_db,
                                     "--image_path",        run.image_dir,   "--output_path",   dir};
  if (run.hierarchical) {
    mapper.insert(mapper.end(), {"--num_workers", run.threads, "--leaf_max_num_images",
                                 std::to_string(options.hierarchical_leaf_images)});
  } else {
    mapper.insert(mapper.end(), {"--Mapper.num_threads", run.threads});
  }
  try {
    RunColmapStep(run.logs, run.mapper_step + suffix, mapper);
  } catch (const Error& e) {
    // One attempt that builds no model (no good initial pair in its matches) is not the end when
    // others remain; without a marker, a rerun tries it again.
    if (attempts == 1) throw;
    LOG_WARNING << "attempt " << attempt << " of " << attempts << " failed: " << e.what();
  }
  std::vector<SparseModelSummary> models;
  for (const std::string& model : ModelFolders(dir)) models.push_back(SummarizeSparseModel(model, attempt));
  return models;
}

// Keeps the best model (the mapper may split a scene into several, and attempts differ), records
// the choice and undistorts the images with it into the workspace.
void UndistortBestModel(const SparseRun& run, const std::vector<SparseModelSummary>& candidates) {
  const int chosen = ChooseSparseModel(candidates);
  if (chosen < 0) {
    throw Error("COLMAP mapper registered no images from " + run.image_dir + " (see " +
                JoinPath(run.logs, "colmap_" + run.mapper_step + "*.log") +
                "): too few matches; try more overlapping images or the exhaustive matcher");
  }
  const SparseModelSummary& best = candidates[chosen];
  for (const SparseModelSummary& c : candidates) {
    LOG_INFO << "COLMAP model " << c.path << ": " << c.registered_images << " registered images, " << c.points
             << " points, reprojection error " << c.mean_reprojection_error << " px"
             << (&c == &best ? "  <- chosen" : "");
  }
  WriteModelChoice(JoinPath(run.logs, "colmap_models.json"), candidates, chosen);
  // A new choice (other attempts, or a workspace from before the choice was recorded) must be
  // undistorted again.
  const std::string chosen_marker = JoinPath(run.logs, "colmap_chosen_model.txt");
  if (!FileExists(chosen_marker) || ReadFileText(chosen_marker) != best.path + "\n") {
    fs::remove(StepMarker(run.logs, "image_undistorter"));
  }
  RunColmapStep(run.logs, "image_undistorter",
                {run.options.colmap_binary, "image_undistorter", "--image_path", run.image_dir, "--input_path",
                 best.path, "--output_path", run.workspace, "--output_type", "COLMAP", "--max_image_size",
                 std::to_string(run.options.undistort_max_image_size)});
  WriteFileAtomically(chosen_marker, [&](std::ostream& out) { out << best.path << "\n"; }, false);
}

}  // namespace

std::string RunColmapSparse(const std::string& image_dir, const std::string& workspace, const ColmapOptions& options) {
  THROW_CHECK(options.Check()) << "invalid COLMAP options";
  CheckImageFolder(image_dir, workspace);
  SparseRun run(options);
  run.image_dir = image_dir;
  run.workspace = workspace;
  run.logs = JoinPath(workspace, "logs");
  run.distorted = JoinPath(workspace, "sparse_distorted");
  run.database = JoinPath(run.distorted, "database.db");
  run.vocab_tree = JoinPath(run.distorted, "vocab_tree.bin");
  run.threads = std::to_string(options.num_threads);
  CreateDirs(run.logs);
  CreateDirs(run.distorted);
  const int num_images = CountImageFiles(image_dir);
  run.matcher = ResolveMatcher(options, num_images) + "_matcher";
  run.hierarchical = ResolveMapper(options, num_images) == "hierarchical";
  run.mapper_step = run.hierarchical ? "hierarchical_mapper" : "mapper";
  LOG_INFO << "COLMAP on " << num_images << " images: " << run.matcher << ", " << run.mapper_step
           << (options.matcher == "auto" || options.mapper == "auto"
                   ? " (auto: large-scene steps from " + std::to_string(options.large_scene_images) + " images)"
                   : std::string());
  Timer total;
  ExtractFeatures(run);
  if (run.matcher == "vocab_tree_matcher") BuildVocabTree(run, num_images);
  if (options.sfm_attempts > 1 && StepDone(run.logs, run.matcher)) {
    THROW_DATA_ERROR(run.database) << "was matched by an earlier run with one attempt, so it no longer holds the "
                                      "features alone that each attempt starts from; rerun with --overwrite to use "
                                      "several attempts";
  }
  std::vector<SparseModelSummary> candidates;
  for (int attempt = 1; attempt <= options.sfm_attempts; ++attempt) {
    for (SparseModelSummary& model : MatchAndMap(run, attempt)) candidates.push_back(std::move(model));
  }
  UndistortBestModel(run, candidates);
  LOG_INFO << "COLMAP sparse reconstruction finished in " << FormatDuration(total.ElapsedSeconds());
  return JoinPath(workspace, "sparse");
}

}  // namespace igev::mvs
