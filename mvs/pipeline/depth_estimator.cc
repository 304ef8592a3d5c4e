#include "mvs/pipeline/depth_estimator.h"

#include <torch/torch.h>

#include <algorithm>
#include <map>
#include <string>

#include <opencv2/imgproc.hpp>

#include "io/base/check.h"
#include "io/base/file_util.h"
#include "io/base/logging.h"
#include "io/base/progress.h"
#include "io/depth_io.h"
#include "io/image_io.h"
#include "io/mvsnet_io.h"
#include "mvs/igev_mvs.h"
#include "mvs/pipeline/depth_outputs.h"
#include "mvs/pipeline/depth_summary.h"
#include "stereo/core/runtime.h"
#include "stereo/core/state_dict.h"

namespace igev::mvs {

bool DepthEstimatorOptions::Check() const {
  return !weights.empty() && num_views >= 2 && iterations >= 1 && max_image_size >= 32 && width >= 0 && height >= 0 &&
         depth_chunk >= 0 && input_scale > 0 && input_scale <= 4;
}

namespace {

// (3, H, W) float tensor in [-1, 1] of an RGB image resized to `size`. The authors' order: map the
// 8-bit image to [-1, 1] in float32 first, then resize the float image (cv2.resize, INTER_LINEAR).
// Resizing the 8-bit image first rounds through OpenCV's fixed-point 8-bit path and moves the depth
// maps by up to a few 1e-4 relative (the e2e fixture's test catches it).
torch::Tensor LoadNormalizedImage(const std::string& path, const WorkingSize& size) {
  cv::Mat f;
  io::ReadImageRgb(path).convertTo(f, CV_32FC3, 2.0 / 255.0, -1.0);
  if (f.cols != size.width || f.rows != size.height) {
    cv::Mat resized;
    cv::resize(f, resized, cv::Size(size.width, size.height), 0, 0, cv::INTER_LINEAR);
    f = resized;
  }
  return torch::from_blob(f.data, {size.height, size.width, 3}, torch::kFloat32).permute({2, 0, 1}).clone();
}

cv::Mat ToMat(const torch::Tensor& map) {  // (H, W) float32 CPU
  const torch::Tensor c = map.to(torch::kCPU, torch::kFloat32).contiguous();
  cv::Mat m(static_cast<int>(c.size(0)), static_cast<int>(c.size(1)), CV_32FC1);
  std::memcpy(m.data, c.data_ptr<float>(), sizeof(float) * c.numel());
  return m;
}

torch::Tensor ToTensor(const Eigen::Matrix4d& m) {
  torch::Tensor t = torch::empty({4, 4}, torch::kFloat64);
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) t[r][c] = m(r, c);
  return t;
}

// A view an earlier run finished: its compute time and iterations from that run's summaries, and its
// statistics from its files, so that a resumed run's summary says the same as an uninterrupted one
// (the confidence map is written before the depth map).
void RecordFinishedView(const ViewOutputPaths& paths, const MvsProblem& problem,
                        const std::map<std::string, ViewDepthResult>& earlier_figures, ViewDepthResult* result) {
  result->status = "skipped (exists)";
  if (const auto it = earlier_figures.find(result->name); it != earlier_figures.end()) {
    result->seconds = it->second.seconds;
    result->iterations_run = it->second.iterations_run;
  }
  try {
    const cv::Mat depth = io::ReadPfm(paths.depth_pfm);
    const cv::Mat in_range = (depth >= problem.depth_min * 0.999) & (depth <= problem.depth_max * 1.001);
    result->valid_fraction = cv::countNonZero(in_range) / static_cast<double>(depth.total());
    result->width = depth.cols;
    result->height = depth.rows;
    if (FileExists(paths.confidence_pfm)) result->mean_confidence = cv::mean(io::ReadPfm(paths.confidence_pfm))[0];
  } catch (const DataError& e) {
    LOG_WARNING << "view " << result->name << ": cannot read its existing outputs (" << e.what() << ")";
  }
}

// The network on one problem: the reference and its first num_views - 1 sources at the working size.
IGEVMVSOutput EstimateProblem(IGEVMVS& net, const MvsScene& scene, const MvsProblem& problem, const WorkingSize& size,
                              int num_views, const torch::Device& device) {
  std::vector<int> views = {problem.ref};
  for (size_t k = 0; k < problem.sources.size() && static_cast<int>(views.size()) < num_views; ++k) {
    views.push_back(problem.sources[k]);
  }
  std::vector<torch::Tensor> images, intrinsics, extrinsics;
  for (int v : views) {
    const MvsView& view = scene.views[v];
    images.push_back(LoadNormalizedImage(view.image_path, size));
    const Eigen::Matrix3d K = ScaleIntrinsics(view.K, view.width, view.height, size.width, size.height);
    torch::Tensor k = torch::eye(3, torch::kFloat64);
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) k[r][c] = K(r, c);
    intrinsics.push_back(k);
    extrinsics.push_back(ToTensor(view.world_to_cam));
  }
  const torch::Tensor imgs = torch::stack(images).unsqueeze(0).to(device);
  const torch::Tensor proj =
      QuarterResolutionProjection(torch::stack(intrinsics).unsqueeze(0), torch::stack(extrinsics).unsqueeze(0))
          .to(device);
  const torch::Tensor dmin = torch::tensor({problem.depth_min}, torch::kFloat64).to(device);
  const torch::Tensor dmax = torch::tensor({problem.depth_max}, torch::kFloat64).to(device);
  torch::InferenceMode guard;
  return net->forward(imgs, proj, dmin, dmax, /*test_mode=*/true);
}

}  // namespace

std::vector<ViewDepthResult> RunDepthEstimation(const MvsScene& scene, const std::string& out_dir,
                                                const DepthEstimatorOptions& options, const DepthWorkShare& share) {
  THROW_CHECK(options.Check()) << "invalid depth-estimation options (weights given? num_views >= 2?)";
  if (!FileExists(options.weights)) THROW_DATA_ERROR(options.weights) << "weights file does not exist";
  THROW_CHECK(share.num_ranks >= 1 && share.rank >= 0 && share.rank < share.num_ranks &&
              (share.owner.empty() || share.owner.size() == scene.problems.size()))
      << "invalid work share: rank " << share.rank << " of " << share.num_ranks << ", " << share.owner.size()
      << " owners for " << scene.problems.size() << " problems";
  CreateDirs(out_dir);
  const int threads = core::SetNumThreads(options.num_threads);
  const torch::Device device(core::CheckDeviceName(options.device));

  IGEVMVSOptions net_options;
  net_options.iterations = options.iterations;
  net_options.depth_chunk = options.depth_chunk;
  net_options.bf16 = options.bf16;
  net_options.adaptive_threshold = options.adaptive_threshold;
  if (options.timm054_stem) net_options.stem_activation = core::StemActivation::kNone;
  IGEVMVS net(net_options);
  core::LoadStateDictStrict(*net, core::LoadCheckpoint(options.weights), options.weights);
  net->eval();
  net->to(device);
  LOG_INFO << "IGEV-MVS: weights " << options.weights << ", " << options.iterations << " iterations, "
           << options.num_views << " views, device " << options.device << ", " << threads << " threads";

  // Rank 0 prepares the folder before any rank writes into it: on a cluster the temporaries of
  // live processes elsewhere would look stale to another node.
  if (share.rank == 0) {
    RemoveStaleTemporaries(out_dir);
    io::WritePairFile(JoinPath(out_dir, "pair.txt"), scene.Pairs());
  }
  if (share.barrier) share.barrier();

  // Compute times and iteration counts of views an earlier run finished, from its summaries, so
  // that a resumed run still reports them (a damaged or missing summary only loses these figures).
  const std::map<std::string, ViewDepthResult> earlier_figures = ReadEarlierDepthFigures(out_dir);
  const auto owned = [&](size_t i) { return share.owner.empty() || share.owner[i] == share.rank; };

  std::vector<ViewDepthResult> results;
  // The summary is rewritten (atomically) as each view finishes, before that view's depth map gets
  // its final name, so that a run killed after any depth map still has that view's figures for the
  // resumed run (which skips the view), and the final summary matches an uninterrupted run's.
  const std::string summary_path = DepthSummaryPath(out_dir, share.rank, share.num_ranks);
  const auto write_summary = [&](const ViewDepthResult* in_progress) {
    WriteDepthSummary(summary_path, scene, options, threads, results, in_progress);
  };
  int num_owned = 0;
  for (size_t i = 0; i < scene.problems.size(); ++i) num_owned += owned(i) ? 1 : 0;
  ProgressReporter progress(share.num_ranks > 1 ? "depth (rank " + std::to_string(share.rank) + "/" + std::to_string(share.num_ranks) + ")" : "depth",
                            num_owned);
  for (size_t problem_index = 0; problem_index < scene.problems.size(); ++problem_index) {
    if (!owned(problem_index)) continue;
    const MvsProblem& problem = scene.problems[problem_index];
    const MvsView& ref = scene.views[problem.ref];
    ViewDepthResult result;
    result.name = ref.name;
    result.depth_min = problem.depth_min;
    result.depth_max = problem.depth_max;
    const ViewOutputPaths paths = MakeViewOutputPaths(out_dir, ref.name);
    if (!options.overwrite && FileExists(paths.depth_pfm)) {
      RecordFinishedView(paths, problem, earlier_figures, &result);
      results.push_back(result);
      progress.Skip(ref.name, "outputs exist; --overwrite recomputes");
      continue;
    }
    Timer timer;
    try {
      const WorkingSize size =
          ComputeWorkingSize(ref.width, ref.height, options.max_image_size, options.width, options.height,
                             options.input_scale);
      const IGEVMVSOutput out = EstimateProblem(net, scene, problem, size, options.num_views, device);
      const cv::Mat depth = ToMat(out.depth[0][0]);
      const cv::Mat confidence = ToMat(out.confidence[0][0]);
      const Eigen::Matrix3d K = ScaleIntrinsics(ref.K, ref.width, ref.height, size.width, size.height);
      const cv::Mat in_range = (depth >= problem.depth_min * 0.999) & (depth <= problem.depth_max * 1.001);
      result.valid_fraction = cv::countNonZero(in_range) / static_cast<double>(depth.total());
      result.mean_confidence = cv::mean(confidence)[0];
      result.width = size.width;
      result.height = size.height;
      result.iterations_run = out.iterations_run;
      result.status = "done";
      result.seconds = timer.ElapsedSeconds();
      write_summary(&result);
      WriteViewOutputs(paths, depth, confidence, K, ref.world_to_cam, problem.depth_min, problem.depth_max);
    } catch (const std::exception& e) {
      result.status = std::string("failed: ") + e.what();
      LOG_WARNING << "view " << ref.name << " failed, skipped: " << e.what();
    }
    result.seconds = timer.ElapsedSeconds();
    results.push_back(result);
    progress.Step(ref.name);
  }

  write_summary(nullptr);
  return results;
}

}  // namespace igev::mvs
