#include "fusion/fusion.h"

#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <cstring>
#include <exception>
#include <functional>
#include <memory>
#include <mutex>
#include <sstream>
#include <thread>
#include <unordered_map>

#include <opencv2/imgproc.hpp>

#include "fusion/consistency.h"
#include "fusion/point_normals.h"
#include "io/base/check.h"
#include "io/base/file_util.h"
#include "io/base/logging.h"
#include "io/base/parallel.h"
#include "io/base/progress.h"
#include "io/depth_io.h"
#include "io/image_io.h"

namespace igev::fusion {

const char* FusionModeName(FusionMode mode) { return mode == FusionMode::kDynamic ? "dynamic" : "fixed"; }

FusionMode ParseFusionMode(const std::string& name) {
  if (name == "dynamic") return FusionMode::kDynamic;
  if (name == "fixed") return FusionMode::kFixed;
  THROW_CHECK(false) << "unknown fusion mode '" << name << "' (expected dynamic or fixed)";
  return FusionMode::kDynamic;
}

bool FusionOptions::Check() const {
  THROW_CHECK(dynamic_target_ratio > 0 && dynamic_target_ratio < 1) << dynamic_target_ratio;
  THROW_CHECK(dynamic_rounds >= 1 && dynamic_rounds <= 16) << dynamic_rounds;
  THROW_CHECK_LT(dynamic_log_scale_min, dynamic_log_scale_max);
  THROW_CHECK(!dynamic_log_scale || std::isfinite(*dynamic_log_scale));
  THROW_CHECK(dynamic_min_confidence >= 0 && dynamic_min_confidence < 1) << dynamic_min_confidence;
  THROW_CHECK_GT(geo_pixel_thres, 0);
  THROW_CHECK_GT(geo_depth_thres, 0);
  THROW_CHECK_GE(geo_mask_thres, 1);
  THROW_CHECK(std::isfinite(photo_thres));
  THROW_CHECK(max_source_views >= 1 && max_source_views <= kDynamicMaxSources) << max_source_views;
  THROW_CHECK_GE(max_cached_views, 1);
  THROW_CHECK_GE(max_cache_bytes, 0);
  THROW_CHECK_GE(block_rows, 1);
  THROW_CHECK_GT(normal_max_depth_jump, 0);
  THROW_CHECK(std::isfinite(min_texture) && min_texture >= 0) << min_texture;
  THROW_CHECK(texture_window >= 3 && texture_window % 2 == 1) << texture_window;
  return true;
}

void SetFusionLimits(FusionOptions* options, bool colmap_workspace, const FusionLimits& given) {
  const FusionOptions authors;
  const auto pick = [colmap_workspace](double value, double workspace_value, double author) {
    return !std::isnan(value) ? value : colmap_workspace ? workspace_value : author;
  };
  options->dynamic_log_scale_min =
      pick(given.min_log_scale, RealSceneFusionDefaults::kMinLogScale, authors.dynamic_log_scale_min);
  options->dynamic_min_confidence =
      pick(given.min_confidence, RealSceneFusionDefaults::kMinConfidence, authors.dynamic_min_confidence);
  options->min_texture = pick(given.min_texture, RealSceneFusionDefaults::kMinTexture, authors.min_texture);
}

void FusionOptions::Print() const {
  LOG_INFO << "Fusion options: mode " << FusionModeName(mode);
  if (mode == FusionMode::kDynamic) {
    if (dynamic_min_confidence > 0) {
      LOG_INFO << "  dynamic: then confidence > " << dynamic_min_confidence;
    }
    if (dynamic_log_scale) {
      LOG_INFO << "  dynamic: given log10 scale t " << *dynamic_log_scale;
    } else {
      LOG_INFO << "  dynamic: target mean kept ratio " << dynamic_target_ratio << ", " << dynamic_rounds
               << " rounds on t in [" << dynamic_log_scale_min << ", " << dynamic_log_scale_max << "], "
               << (dynamic_search == DynamicSearch::kOnePass ? "one-pass search" : "recompute per round");
    }
  } else {
    LOG_INFO << "  fixed: geo_pixel_thres " << geo_pixel_thres << " px, geo_depth_thres " << geo_depth_thres
             << ", geo_mask_thres " << geo_mask_thres << ", photo_thres " << photo_thres;
  }
  if (min_texture > 0) {
    LOG_INFO << "  texture: grey-level deviation >= " << min_texture << " over " << texture_window << "x"
             << texture_window;
  }
  LOG_INFO << "  max_source_views " << max_source_views << ", cache " << max_cached_views << " views / "
           << (max_cache_bytes >> 20) << " MiB, threads " << num_threads << ", normals "
           << (estimate_normals ? "on" : "off");
}

namespace {

std::shared_ptr<const ViewMaps> LoadViewMaps(const FusionView& view) {
  auto maps = std::make_shared<ViewMaps>();
  const cv::Mat depth = io::ReadFloatMap(view.depth_path);
  if (depth.empty()) THROW_DATA_ERROR(view.depth_path) << "empty depth map";
  if (depth.channels() != 1) {
    THROW_DATA_ERROR(view.depth_path) << "expected a 1-channel depth map, got " << depth.channels() << " channels";
  }
  depth.convertTo(maps->depth, CV_32F);
  if (!view.confidence_path.empty()) {
    if (!FileExists(view.confidence_path)) {
      LOG_WARNING << "View " << view.name << ": confidence map " << view.confidence_path
                  << " does not exist; its confidence test is off";
    } else {
      const cv::Mat conf = io::ReadFloatMap(view.confidence_path);
      if (conf.empty() || conf.channels() != 1) {
        THROW_DATA_ERROR(view.confidence_path) << "expected a 1-channel confidence map";
      }
      conf.convertTo(maps->confidence, CV_32F);
      if (maps->confidence.size() != maps->depth.size()) {
        // Some networks emit confidence at a lower resolution; bring it to the depth map's grid.
        cv::resize(maps->confidence, maps->confidence, maps->depth.size(), 0, 0, cv::INTER_LINEAR);
      }
    }
  }
  return maps;
}

// Reference colours as the authors compute them: float32 rgb / 255, cv2.resize(INTER_LINEAR) to the
// depth size, then uint8(rgb01 * 255) (truncation, so 255 may become 254).
cv::Mat ReferenceColors(const std::string& path, cv::Size size) {
  const cv::Mat rgb = io::ReadImageRgb(path);
  cv::Mat rgb01(rgb.size(), CV_32FC3);
  for (int y = 0; y < rgb.rows; ++y) {
    const uint8_t* src = rgb.ptr<uint8_t>(y);
    float* dst = rgb01.ptr<float>(y);
    for (int i = 0; i < rgb.cols * 3; ++i) dst[i] = static_cast<float>(src[i]) / 255.0f;
  }
  if (rgb01.size() != size) cv::resize(rgb01, rgb01, size, 0, 0, cv::INTER_LINEAR);
  cv::Mat colors(size, CV_8UC3);
  for (int y = 0; y < size.height; ++y) {
    const float* src = rgb01.ptr<float>(y);
    uint8_t* dst = colors.ptr<uint8_t>(y);
    for (int i = 0; i < size.width * 3; ++i) {
      dst[i] = static_cast<uint8_t>(std::clamp(src[i] * 255.0f, 0.0f, 255.0f));
    }
  }
  return colors;
}

// Standard deviation of the grey levels (0-255) over a window x window box around each pixel
// (replicated borders), from the reference colours.
cv::Mat LocalGreyDeviation(const cv::Mat& colors_rgb, int window) {
  cv::Mat grey;
  cv::cvtColor(colors_rgb, grey, cv::COLOR_RGB2GRAY);
  grey.convertTo(grey, CV_32F);
  cv::Mat mean, mean_sq;
  const cv::Size box(window, window);
  cv::blur(grey, mean, box, cv::Point(-1, -1), cv::BORDER_REPLICATE);
  cv::blur(grey.mul(grey), mean_sq, box, cv::Point(-1, -1), cv::BORDER_REPLICATE);
  cv::Mat variance = cv::max(mean_sq - mean.mul(mean), 0.0);
  cv::Mat deviation;
  cv::sqrt(variance, deviation);
  return deviation;
}

enum class PassKind {
  kHistogram,  // per-pixel largest kept grid index (dynamic, one-pass search)
  kCount,      // kept count at given dynamic thresholds
  kOutput,     // masks and fused depth (dynamic at given thresholds, or fixed)
};

struct ViewPassResult {
  std::vector<int64_t> histogram;
  int64_t kept = 0;      // pixels kept (fused)
  int64_t geo_kept = 0;  // pixels passing the geometric test (what the dynamic search counts)
  cv::Mat mask;      // CV_8UC1 0/1 final mask = fused pixels (kOutput)
  cv::Mat geo_mask;  // CV_8UC1 0/1 geometric test alone (differs from mask by the confidence and texture tests)
  cv::Mat depth;  // CV_64FC1 fused depth where mask (kOutput)
  cv::Mat colors;  // CV_8UC3 RGB reference colours at the depth size (kOutput)
};

struct PreparedView {
  bool usable = false;  // depth map, image and camera are fine
  FusionCamera camera;
  std::vector<int> sources;  // indices into the input views
  bool reference = false;
};

class Fuser {
 public:
  Fuser(const FusionInput& input, const FusionOptions& options, cluster::ProcessGroup* group)
      : input_(input),
        options_(options),
        group_(group != nullptr && group->size() > 1 ? group : nullptr),
        threads_(ResolveThreads(options.num_threads)),
        cache_([this](int index) { return LoadViewMaps(input_.views[index]); }, options.max_cached_views,
               options.max_cache_bytes) {}

  FusionResult Run(const std::string& mask_dir);

 private:
  void Prepare();
  void CheckViews();
  void ChooseReferences(const std::unordered_map<int, int>& index_of);
  ViewPassResult ProcessView(int index, PassKind kind, const DynamicThresholds* thresholds,
                             const DynamicGrid* grid);
  void EmitView(int index, const ViewPassResult& pass, io::PointCloud* cloud, const std::string& mask_dir);
  // The reference colours at `size`; grey (and *ok false) where the image fails to decode.
  cv::Mat LoadColors(int index, cv::Size size, bool* ok) const;
  // Runs kind over all reference views; returns the ratio of pixels passing the geometric test per
  // reference view (in order), which is what the dynamic search compares with its target.
  std::vector<double> Pass(PassKind kind, const DynamicThresholds* thresholds, const DynamicGrid* grid,
                           std::vector<std::vector<int64_t>>* histograms, FusionResult* result,
                           const std::string& mask_dir);
  double MeanRatio(const std::vector<double>& ratios) const {
    return NumpyPairwiseSum(ratios.data(), ratios.size()) / static_cast<double>(ratios.size());
  }
  // Whether this rank runs reference view references_[v] (always, in one process).
  bool Owns(size_t v) const { return group_ == nullptr || owner_[v] == group_->rank(); }
  // Several ranks: rank 0 gets every rank's points, interleaved back into reference-view order.
  void GatherCloud(io::PointCloud* cloud) const;

  const FusionInput& input_;
  const FusionOptions& options_;
  cluster::ProcessGroup* group_;  // null: one process
  std::vector<int> owner_;        // rank of each reference view (several ranks)
  int threads_;
  ViewCache cache_;
  std::vector<PreparedView> views_;
  std::vector<int> references_;
  std::vector<ViewFusionStats> stats_;
  int passes_ = 0;
};

void Fuser::Prepare() {
  const int n = static_cast<int>(input_.views.size());
  views_.assign(n, PreparedView());
  stats_.assign(n, ViewFusionStats());
  std::unordered_map<int, int> index_of;
  for (int i = 0; i < n; ++i) {
    const FusionView& view = input_.views[i];
    THROW_CHECK(index_of.emplace(view.id, i).second) << "duplicate view id " << view.id << " (" << view.name << ")";
    stats_[i].id = view.id;
    stats_[i].name = view.name;
  }
  CheckViews();
  ChooseReferences(index_of);
  if (references_.empty()) THROW_DATA_ERROR("fusion input") << "no view can be fused (see the warnings above)";
  if (group_ != nullptr) {
    std::vector<double> costs;
    for (int index : references_) {
      costs.push_back(static_cast<double>(stats_[index].width) * stats_[index].height * stats_[index].num_sources);
    }
    owner_ = cluster::AssignByCost(costs, group_->size());
  }
}

// Reads every view's depth map size and builds its camera, or records why the view is skipped.
// Several ranks check a share each (round robin: the loads are what costs) and then share what
// they found, so that every rank prepares the same views, references and sources.
void Fuser::CheckViews() {
  const int n = static_cast<int>(input_.views.size());
  const int rank = group_ != nullptr ? group_->rank() : 0;
  const int ranks = group_ != nullptr ? group_->size() : 1;
  constexpr int kFields = 5;  // usable, depth width, depth height, camera width, camera height
  std::vector<int64_t> checked(static_cast<size_t>(kFields) * n, 0);
  std::string problems;       // "<index>\t<problem>\n" of the views this rank skipped
  ProgressReporter progress("fusion: checking view", (n - rank + ranks - 1) / ranks);
  for (int i = rank; i < n; i += ranks) {
    const FusionView& view = input_.views[i];
    std::string problem;
    try {
      if (view.depth_path.empty() || !FileExists(view.depth_path)) {
        THROW_DATA_ERROR(view.depth_path.empty() ? view.name : view.depth_path) << "depth map does not exist";
      }
      if (view.image_path.empty() || !FileExists(view.image_path)) {
        THROW_DATA_ERROR(view.image_path.empty() ? view.name : view.image_path) << "image does not exist";
      }
      const std::shared_ptr<const ViewMaps> maps = cache_.Get(i);
      const cv::Size image_size = io::ReadImageSize(view.image_path);
      const int cam_w = view.camera_width > 0 ? view.camera_width : image_size.width;
      const int cam_h = view.camera_height > 0 ? view.camera_height : image_size.height;
      try {
        views_[i].camera = MakeFusionCamera(view.camera, cam_w, cam_h, maps->depth.cols, maps->depth.rows);
      } catch (const DataError&) {
        throw;
      } catch (const Error& e) {
        THROW_DATA_ERROR(view.name) << "bad camera: " << e.what();
      }
      stats_[i].width = maps->depth.cols;
      stats_[i].height = maps->depth.rows;
      views_[i].usable = true;
      const int64_t fields[kFields] = {1, maps->depth.cols, maps->depth.rows, cam_w, cam_h};
      std::copy(fields, fields + kFields, checked.begin() + static_cast<size_t>(kFields) * i);
    } catch (const DataError& e) {
      if (!options_.skip_bad_views) throw;
      problem = e.what();
    }
    if (!problem.empty()) {
      LOG_WARNING << "Skipping view " << view.name << ": " << problem;
      stats_[i].skipped = problem;
      std::replace(problem.begin(), problem.end(), '\n', ' ');
      problems += std::to_string(i) + "\t" + problem + "\n";
      progress.Skip(view.name, "bad input");
    } else {
      progress.Step(view.name);
    }
  }
  if (group_ != nullptr) {
    group_->AllreduceSum(&checked);
    std::string all_problems;
    for (const std::string& part : group_->GatherStrings(problems, 0)) all_problems += part;
    std::istringstream lines(group_->Broadcast(all_problems, 0));
    for (std::string line; std::getline(lines, line);) {
      const size_t tab = line.find('\t');
      stats_[std::stoi(line.substr(0, tab))].skipped = line.substr(tab + 1);
    }
    for (int i = 0; i < n; ++i) {
      const int64_t* f = checked.data() + static_cast<size_t>(kFields) * i;
      if (i % ranks == rank || f[0] == 0) continue;
      // Checked by another rank, which built this camera without error.
      views_[i].camera = MakeFusionCamera(input_.views[i].camera, static_cast<int>(f[3]), static_cast<int>(f[4]),
                                          static_cast<int>(f[1]), static_cast<int>(f[2]));
      stats_[i].width = static_cast<int>(f[1]);
      stats_[i].height = static_cast<int>(f[2]);
      views_[i].usable = true;
    }
  }
}

// The usable sources of each usable view (at most max_source_views); views with none are not references.
void Fuser::ChooseReferences(const std::unordered_map<int, int>& index_of) {
  const int n = static_cast<int>(input_.views.size());
  int capped = 0;
  for (int i = 0; i < n; ++i) {
    if (!views_[i].usable) continue;
    const FusionView& view = input_.views[i];
    std::vector<int> dropped;
    for (int id : view.source_ids) {
      auto it = index_of.find(id);
      if (it == index_of.end()) {
        LOG_WARNING << "View " << view.name << ": source id " << id << " is not an input view; ignored";
        continue;
      }
      if (it->second == i) continue;
      if (!views_[it->second].usable) {
        dropped.push_back(id);
        continue;
      }
      if (std::find(views_[i].sources.begin(), views_[i].sources.end(), it->second) != views_[i].sources.end()) {
        continue;
      }
      views_[i].sources.push_back(it->second);
    }
    if (!dropped.empty()) {
      std::ostringstream ids;
      for (size_t k = 0; k < dropped.size(); ++k) ids << (k ? ", " : "") << dropped[k];
      LOG_WARNING << "View " << view.name << ": dropping skipped source view(s) " << ids.str();
    }
    if (static_cast<int>(views_[i].sources.size()) > options_.max_source_views) {
      views_[i].sources.resize(options_.max_source_views);
      ++capped;
    }
    if (views_[i].sources.empty()) {
      LOG_WARNING << "Skipping view " << view.name << " as a reference: it has no usable source views";
      stats_[i].skipped = "no usable source views";
      continue;
    }
    views_[i].reference = true;
    stats_[i].num_sources = static_cast<int>(views_[i].sources.size());
    references_.push_back(i);
  }
  if (capped > 0) {
    LOG_WARNING << capped << " view(s) list more than " << options_.max_source_views
                << " sources; only the first " << options_.max_source_views
                << " are used (the dynamic filter is defined for at most " << kDynamicMaxSources << ")";
  }
}

ViewPassResult Fuser::ProcessView(int index, PassKind kind, const DynamicThresholds* thresholds,
                                  const DynamicGrid* grid) {
  const PreparedView& ref = views_[index];
  const std::shared_ptr<const ViewMaps> ref_maps = cache_.Get(index);
  const cv::Mat& ref_depth = ref_maps->depth;
  const int num_sources = static_cast<int>(ref.sources.size());
  std::vector<std::shared_ptr<const ViewMaps>> src_maps;
  std::vector<PairTransform> pairs;
  for (int s : ref.sources) {
    src_maps.push_back(cache_.Get(s));
    pairs.push_back(MakePairTransform(ref.camera, views_[s].camera));
  }
  const int width = ref_depth.cols, height = ref_depth.rows;
  const bool dynamic = options_.mode == FusionMode::kDynamic;
  // The dynamic search counts geometric passes alone; its optional confidence test is applied to the output.
  const bool has_conf = !ref_maps->confidence.empty() &&
                        (!dynamic || (options_.dynamic_min_confidence > 0 && kind == PassKind::kOutput));
  const float depth_thres = static_cast<float>(options_.geo_depth_thres);
  const float min_confidence = static_cast<float>(dynamic ? options_.dynamic_min_confidence : options_.photo_thres);

  ViewPassResult result;
  cv::Mat texture;  // grey-level deviation, where the texture test applies
  if (kind == PassKind::kOutput) {
    bool colors_ok = false;
    result.colors = LoadColors(index, ref_depth.size(), &colors_ok);
    if (options_.min_texture > 0 && colors_ok) texture = LocalGreyDeviation(result.colors, options_.texture_window);
    result.mask = cv::Mat::zeros(height, width, CV_8UC1);
    result.geo_mask = cv::Mat::zeros(height, width, CV_8UC1);
    result.depth = cv::Mat::zeros(height, width, CV_64FC1);
  }
  const int num_blocks = (height + options_.block_rows - 1) / options_.block_rows;
  const int threads = std::min(threads_, num_blocks);
  std::vector<std::vector<PairGeometry>> scratch(threads, std::vector<PairGeometry>(num_sources));
  std::vector<std::vector<int64_t>> histograms(
      threads, std::vector<int64_t>(kind == PassKind::kHistogram ? grid->steps() : 0, 0));
  std::vector<int64_t> kept(threads, 0), geo_kept(threads, 0);

  ParallelFor(num_blocks, threads, [&](int block, int thread) {
    const int row_begin = block * options_.block_rows;
    const int row_end = std::min(height, row_begin + options_.block_rows);
    std::vector<PairGeometry>& geo = scratch[thread];
    for (int s = 0; s < num_sources; ++s) {
      ComputePairGeometry(ref_depth, ref.camera, src_maps[s]->depth, views_[ref.sources[s]].camera, pairs[s],
                          row_begin, row_end, &geo[s]);
    }
    double pixel_dist[kDynamicMaxSources];
    float pixel_rel[kDynamicMaxSources];
    int min_level[kDynamicMaxSources];
    for (int y = row_begin; y < row_end; ++y) {
      const float* d_row = ref_depth.ptr<float>(y);
      for (int x = 0; x < width; ++x) {
        const size_t i = static_cast<size_t>(y - row_begin) * width + x;
        const float d_ref = d_row[x];
        // Non-positive depth means "invalid" in every format we read; the authors never see one.
        const bool valid = d_ref > 0 && std::isfinite(d_ref);
        if (kind == PassKind::kHistogram) {
          int k = 0;
          if (valid) {
            for (int s = 0; s < num_sources; ++s) {
              pixel_dist[s] = geo[s].dist[i];
              pixel_rel[s] = geo[s].rel[i];
            }
            k = grid->CriticalIndex(pixel_dist, pixel_rel, num_sources);
          }
          ++histograms[thread][k];
          continue;
        }
        bool geo_ok = false;
        float sum = 0.0f;  // sum(all_srcview_depth_ests): float32, source order
        int consistent = 0;
        if (dynamic) {
          for (int s = 0; s < num_sources; ++s) {
            int level = kDynamicMinLevel;
            while (level <= kDynamicMaxLevel && !thresholds->Pass(level, geo[s].dist[i], geo[s].rel[i])) ++level;
            min_level[s] = level;
            if (level <= kDynamicMaxLevel) {  // passes level 10: enters the average
              sum += geo[s].depth_reproj[i];
              ++consistent;
            }
          }
          geo_ok = valid && DynamicKeep(min_level, num_sources);
        } else {
          for (int s = 0; s < num_sources; ++s) {
            if (geo[s].dist[i] < options_.geo_pixel_thres && geo[s].rel[i] < depth_thres) {
              sum += geo[s].depth_reproj[i];
              ++consistent;
            }
          }
          geo_ok = valid && consistent >= options_.geo_mask_thres;
        }
        if (!geo_ok) continue;
        ++geo_kept[thread];
        if (kind == PassKind::kOutput) result.geo_mask.at<uint8_t>(y, x) = 1;
        const bool keep = (!has_conf || ref_maps->confidence.at<float>(y, x) > min_confidence) &&
                          (texture.empty() || texture.at<float>(y, x) >= options_.min_texture);
        if (!keep) continue;
        ++kept[thread];
        if (kind == PassKind::kOutput) {
          result.mask.at<uint8_t>(y, x) = 1;
          result.depth.at<double>(y, x) =
              static_cast<double>(sum + d_ref) / static_cast<double>(consistent + 1);
        }
      }
    }
  });
  for (int64_t k : kept) result.kept += k;
  for (int64_t k : geo_kept) result.geo_kept += k;
  if (kind == PassKind::kHistogram) {
    result.histogram.assign(grid->steps(), 0);
    for (const auto& h : histograms) {
      for (int k = 0; k < grid->steps(); ++k) result.histogram[k] += h[k];
    }
  }
  return result;
}

cv::Mat Fuser::LoadColors(int index, cv::Size size, bool* ok) const {
  const FusionView& view = input_.views[index];
  *ok = true;
  try {
    return ReferenceColors(view.image_path, size);
  } catch (const DataError& e) {
    // Only the header was checked up front; a file that fails to decode costs its colours (and its
    // texture test) only.
    if (!options_.skip_bad_views) throw;
    LOG_WARNING << "View " << view.name << ": " << e.what() << "; its points are grey, with no texture test";
    *ok = false;
    return cv::Mat(size, CV_8UC3, cv::Scalar(128, 128, 128));
  }
}

void Fuser::EmitView(int index, const ViewPassResult& pass, io::PointCloud* cloud, const std::string& mask_dir) {
  const FusionView& view = input_.views[index];
  const FusionCamera& cam = views_[index].camera;
  if (!mask_dir.empty()) {
    // The authors' dynamic filter has no photometric term: final == geo there unless a confidence or texture test applies.
    const cv::Mat geo255 = pass.geo_mask * 255;
    const cv::Mat final255 = pass.mask * 255;
    io::WriteImageRaw(JoinPath(mask_dir, view.name + "_geo.png"), geo255);
    io::WriteImageRaw(JoinPath(mask_dir, view.name + "_final.png"), final255);
  }
  const cv::Mat& colors = pass.colors;
  const std::vector<Eigen::Vector3d> normals =
      options_.estimate_normals ? EstimateDepthMapNormals(pass.depth, pass.mask, cam, options_.normal_max_depth_jump)
                                : std::vector<Eigen::Vector3d>();
  const Eigen::Matrix3d& Ki = cam.K_inv;
  const Eigen::Matrix4d& W = cam.world_from_cam;
  size_t n = 0;
  for (int y = 0; y < pass.mask.rows; ++y) {
    const uint8_t* m = pass.mask.ptr<uint8_t>(y);
    const double* d_row = pass.depth.ptr<double>(y);
    const uint8_t* c = colors.ptr<uint8_t>(y);
    for (int x = 0; x < pass.mask.cols; ++x) {
      if (!m[x]) continue;
      const double d = d_row[x];
      const double p0 = x * d, p1 = y * d, p2 = d;
      const double a0 = Ki(0, 0) * p0 + Ki(0, 1) * p1 + Ki(0, 2) * p2;
      const double a1 = Ki(1, 0) * p0 + Ki(1, 1) * p1 + Ki(1, 2) * p2;
      const double a2 = Ki(2, 0) * p0 + Ki(2, 1) * p1 + Ki(2, 2) * p2;
      cloud->points.emplace_back(static_cast<float>(W(0, 0) * a0 + W(0, 1) * a1 + W(0, 2) * a2 + W(0, 3)),
                                 static_cast<float>(W(1, 0) * a0 + W(1, 1) * a1 + W(1, 2) * a2 + W(1, 3)),
                                 static_cast<float>(W(2, 0) * a0 + W(2, 1) * a1 + W(2, 2) * a2 + W(2, 3)));
      cloud->colors.push_back({c[3 * x], c[3 * x + 1], c[3 * x + 2]});
      if (options_.estimate_normals) cloud->normals.push_back(normals[n].cast<float>());
      ++n;
    }
  }
}

std::vector<double> Fuser::Pass(PassKind kind, const DynamicThresholds* thresholds, const DynamicGrid* grid,
                                std::vector<std::vector<int64_t>>* histograms, FusionResult* result,
                                const std::string& mask_dir) {
  ++passes_;
  const char* what = kind == PassKind::kHistogram ? "fusion (search pass)"
                     : kind == PassKind::kCount   ? "fusion (search round)"
                                                  : "fusion";
  const size_t num_refs = references_.size();
  int owned = 0;
  for (size_t v = 0; v < num_refs; ++v) owned += Owns(v) ? 1 : 0;
  ProgressReporter progress(group_ != nullptr ? std::string(what) + " (rank " + std::to_string(group_->rank()) + "/" +
                                                    std::to_string(group_->size()) + ")"
                                              : std::string(what),
                            owned);
  // Per reference view: pixels passing the geometric test, and kept by every test.
  std::vector<int64_t> geo_kept(num_refs, 0), kept(num_refs, 0);
  for (size_t v = 0; v < num_refs; ++v) {
    const int index = references_[v];
    if (!Owns(v)) {
      if (kind == PassKind::kHistogram) histograms->push_back(std::vector<int64_t>(grid->steps(), 0));
      continue;
    }
    ViewPassResult pass = ProcessView(index, kind, thresholds, grid);
    if (kind == PassKind::kHistogram) histograms->push_back(std::move(pass.histogram));
    geo_kept[v] = pass.geo_kept;
    kept[v] = pass.kept;
    if (kind == PassKind::kOutput) EmitView(index, pass, &result->cloud, mask_dir);
    progress.Step(input_.views[index].name);
  }
  // Several ranks: every rank needs every view's counts, to take the same search step and write
  // the same summary; summing vectors that are zero where a rank does not own the view shares them.
  if (group_ != nullptr) {
    if (kind == PassKind::kHistogram) {
      const size_t steps = static_cast<size_t>(grid->steps());
      std::vector<int64_t> flat(num_refs * steps);
      for (size_t v = 0; v < num_refs; ++v) std::copy((*histograms)[v].begin(), (*histograms)[v].end(), flat.begin() + v * steps);
      group_->AllreduceSum(&flat);
      for (size_t v = 0; v < num_refs; ++v) {
        std::copy(flat.begin() + v * steps, flat.begin() + (v + 1) * steps, (*histograms)[v].begin());
      }
    } else {
      std::vector<int64_t> counts(geo_kept);
      counts.insert(counts.end(), kept.begin(), kept.end());
      group_->AllreduceSum(&counts);
      std::copy(counts.begin(), counts.begin() + num_refs, geo_kept.begin());
      std::copy(counts.begin() + num_refs, counts.end(), kept.begin());
    }
  }
  std::vector<double> ratios;
  if (kind == PassKind::kHistogram) return ratios;
  for (size_t v = 0; v < num_refs; ++v) {
    const int index = references_[v];
    const double num_pixels = static_cast<double>(stats_[index].width) * stats_[index].height;
    ratios.push_back(static_cast<double>(geo_kept[v]) / num_pixels);  // np.mean(geo_mask)
    if (kind == PassKind::kOutput) {
      stats_[index].kept = kept[v];
      stats_[index].geo_kept = geo_kept[v];
      stats_[index].kept_ratio = static_cast<double>(kept[v]) / num_pixels;
      stats_[index].fused = true;
    }
  }
  return ratios;
}

void Fuser::GatherCloud(io::PointCloud* cloud) const {
  // Each rank's cloud holds its own views' points, view after view in reference order.
  const bool normals = options_.estimate_normals;
  const size_t point_bytes = sizeof(Eigen::Vector3f) * (normals ? 2 : 1) + 3;
  std::string mine(cloud->size() * point_bytes, '\0');
  char* out = mine.data();
  for (size_t i = 0; i < cloud->size(); ++i) {
    std::memcpy(out, cloud->points[i].data(), sizeof(Eigen::Vector3f));
    out += sizeof(Eigen::Vector3f);
    if (normals) {
      std::memcpy(out, cloud->normals[i].data(), sizeof(Eigen::Vector3f));
      out += sizeof(Eigen::Vector3f);
    }
    std::memcpy(out, cloud->colors[i].data(), 3);
    out += 3;
  }
  const std::vector<std::string> all = group_->GatherStrings(mine, 0);
  *cloud = io::PointCloud();
  if (group_->rank() != 0) return;
  std::vector<size_t> cursor(all.size(), 0);
  for (size_t v = 0; v < references_.size(); ++v) {
    const int r = owner_[v];
    for (int64_t k = 0; k < stats_[references_[v]].kept; ++k) {
      THROW_CHECK(cursor[r] + point_bytes <= all[r].size()) << "fusion: rank " << r << " sent fewer points than it counted";
      const char* in = all[r].data() + cursor[r];
      Eigen::Vector3f p, n;
      std::memcpy(p.data(), in, sizeof(p));
      in += sizeof(p);
      if (normals) {
        std::memcpy(n.data(), in, sizeof(n));
        in += sizeof(n);
        cloud->normals.push_back(n);
      }
      cloud->points.push_back(p);
      std::array<uint8_t, 3> c;
      std::memcpy(c.data(), in, 3);
      cloud->colors.push_back(c);
      cursor[r] += point_bytes;
    }
  }
}

FusionResult Fuser::Run(const std::string& mask_dir) {
  Timer timer;
  options_.Print();
  // Rank 0 has removed the temporaries of a killed run before any rank writes masks.
  if (group_ != nullptr) group_->Barrier();
  Prepare();
  if (!mask_dir.empty()) CreateDirs(mask_dir);
  FusionResult result;
  FusionSummary& summary = result.summary;
  summary.mode = FusionModeName(options_.mode);
  summary.num_reference_views = static_cast<int>(references_.size());
  LOG_INFO << "Fusing " << references_.size() << " reference views (" << input_.views.size() << " views)"
           << (group_ != nullptr ? " on " + std::to_string(group_->size()) + " ranks" : std::string());

  if (options_.mode == FusionMode::kFixed) {
    Pass(PassKind::kOutput, nullptr, nullptr, nullptr, &result, mask_dir);
  } else if (options_.dynamic_log_scale) {
    summary.dynamic_search = "given";
    summary.log_scale = *options_.dynamic_log_scale;
    const DynamicThresholds thresholds = MakeDynamicThresholds(summary.log_scale);
    const std::vector<double> ratios = Pass(PassKind::kOutput, &thresholds, nullptr, nullptr, &result, mask_dir);
    summary.rounds.push_back({summary.log_scale, MeanRatio(ratios)});
  } else if (options_.dynamic_search == DynamicSearch::kRecompute) {
    summary.dynamic_search = "recompute";
    double left = options_.dynamic_log_scale_min, right = options_.dynamic_log_scale_max;
    for (int round = 0; round < options_.dynamic_rounds; ++round) {
      const double t = (left + right) / 2;
      const DynamicThresholds thresholds = MakeDynamicThresholds(t);
      const bool last = round + 1 == options_.dynamic_rounds;
      const std::vector<double> ratios =
          Pass(last ? PassKind::kOutput : PassKind::kCount, &thresholds, nullptr, nullptr, &result, mask_dir);
      const double mean = MeanRatio(ratios);
      summary.rounds.push_back({t, mean});
      LOG_INFO << "Dynamic search round " << round + 1 << ": t = " << t << ", mean kept ratio " << mean;
      if (last) summary.log_scale = t;
      if (mean >= options_.dynamic_target_ratio) {
        left = t;
      } else {
        right = t;
      }
    }
  } else {
    summary.dynamic_search = "one_pass";
    const DynamicGrid grid(options_.dynamic_log_scale_min, options_.dynamic_log_scale_max, options_.dynamic_rounds);
    std::vector<std::vector<int64_t>> histograms;
    Pass(PassKind::kHistogram, nullptr, &grid, &histograms, &result, mask_dir);
    // kept_at[v][k] = pixels of view v kept at grid index k (suffix sums of the histogram).
    for (auto& h : histograms) {
      for (int k = grid.steps() - 2; k >= 0; --k) h[k] += h[k + 1];
    }
    int lo = 0, hi = grid.steps(), final_k = 0;
    std::vector<double> round_ratios(references_.size());
    for (int round = 0; round < options_.dynamic_rounds; ++round) {
      const int k = (lo + hi) / 2;
      for (size_t v = 0; v < references_.size(); ++v) {
        const int index = references_[v];
        round_ratios[v] = static_cast<double>(histograms[v][k]) /
                          (static_cast<double>(stats_[index].width) * stats_[index].height);
      }
      const double mean = MeanRatio(round_ratios);
      summary.rounds.push_back({grid.LogScale(k), mean});
      LOG_INFO << "Dynamic search round " << round + 1 << ": t = " << grid.LogScale(k) << ", mean kept ratio "
               << mean;
      final_k = k;
      if (mean >= options_.dynamic_target_ratio) {
        lo = k;
      } else {
        hi = k;
      }
    }
    summary.log_scale = grid.LogScale(final_k);
    const DynamicThresholds thresholds = MakeDynamicThresholds(summary.log_scale);
    Pass(PassKind::kOutput, &thresholds, nullptr, nullptr, &result, mask_dir);
    for (size_t v = 0; v < references_.size(); ++v) {
      const int index = references_[v];
      if (stats_[index].geo_kept != histograms[v][final_k]) {
        // Would mean the one-pass bookkeeping disagrees with the direct test; the output is still the
        // direct test's, but the chosen t may differ from the authors' search.
        LOG_WARNING << "View " << stats_[index].name << ": one-pass search predicted " << histograms[v][final_k]
                    << " kept pixels, the output pass kept " << stats_[index].geo_kept;
      }
    }
  }
  if (group_ != nullptr) GatherCloud(&result.cloud);
  std::vector<double> kept_ratios;  // after every test (the search's ratios count the geometric test alone)
  for (int index : references_) kept_ratios.push_back(stats_[index].kept_ratio);
  summary.mean_kept_ratio = kept_ratios.empty() ? 0 : MeanRatio(kept_ratios);
  summary.views = stats_;
  summary.num_points = 0;
  for (int index : references_) summary.num_points += stats_[index].kept;
  summary.passes = passes_;
  summary.cache = cache_.stats();
  summary.num_ranks = group_ != nullptr ? group_->size() : 1;
  if (group_ != nullptr) {  // counts summed over the ranks; the peaks are the largest rank's
    std::vector<int64_t> counts = {summary.cache.hits, summary.cache.misses, summary.cache.evictions};
    group_->AllreduceSum(&counts);
    std::vector<int64_t> peaks = {summary.cache.peak_bytes, summary.cache.peak_entries};
    group_->AllreduceMax(&peaks);
    summary.cache.hits = counts[0];
    summary.cache.misses = counts[1];
    summary.cache.evictions = counts[2];
    summary.cache.peak_bytes = peaks[0];
    summary.cache.peak_entries = static_cast<int>(peaks[1]);
  }
  summary.seconds = timer.ElapsedSeconds();
  LOG_INFO << "Fusion: " << summary.num_points << " points from " << references_.size() << " views, mean kept ratio "
           << summary.mean_kept_ratio
           << (options_.mode == FusionMode::kDynamic ? ", t = " + std::to_string(summary.log_scale) : std::string())
           << ", " << FormatDuration(summary.seconds) << " (" << passes_ << " passes, " << summary.cache.misses
           << " depth-map loads)";
  return result;
}

}  // namespace

FusionResult FuseDepthMaps(const FusionInput& input, const FusionOptions& options, const std::string& mask_dir,
                           cluster::ProcessGroup* group) {
  THROW_CHECK(options.Check());
  THROW_CHECK(!input.views.empty()) << "fusion: no views";
  Fuser fuser(input, options, group);
  return fuser.Run(mask_dir);
}

}  // namespace igev::fusion
