// The depth-estimation controller: runs IGEV-MVS over the problems of an MvsScene and writes every
// view's outputs (depth_outputs.h) plus pair.txt and depth_summary.json into the output folder.
//
// Preprocessing follows the authors' dtu_yao_eval.py exactly: RGB read as 8-bit, scaled to [-1, 1]
// as 2·(rgb/255) − 1 in float32, then resized with bilinear interpolation (cv::resize INTER_LINEAR,
// as cv2.resize) to the working size, intrinsics scaled per axis without half-pixel terms; the reference
// and the first num_views−1 sources of its list; the depth range of the problem. So with the DTU
// layout, the same checkpoint gives the same depth maps as their evaluate_mvs.py.
//
// Resume: a view whose depth PFM exists is skipped unless `overwrite` is set (the PFM is written
// last, atomically). A view that fails (unreadable image, ...) is logged with its name and skipped;
// the others go on, and the summary lists it as failed.
#pragma once

#include <functional>
#include <string>
#include <vector>

#include "mvs/pipeline/mvs_scene.h"

namespace igev::mvs {

struct DepthEstimatorOptions {
  std::string weights;            // checkpoint (.ckpt/.pth, the authors' format or ours); required
  int num_views = 5;              // reference + sources fed to the network (evaluate_mvs.py --n_views 5)
  int iterations = 32;            // GRU iterations (evaluate_mvs.py --iteration 32)
  int max_image_size = 640;       // longer side of the working size (CPU-friendly default)
  int width = 0;                  // explicit working size (both > 0: overrides max_image_size;
  int height = 0;                 //   rounded to multiples of 32)
  double input_scale = 1.0;       // the working size under max_image_size times this (ComputeWorkingSize):
                                  //   above 1 enlarges small images; (0, 4]
  std::string device = "cpu";     // "cpu" or "cuda[:N]" when LibTorch has CUDA
  int num_threads = 0;            // 0: all cores
  bool overwrite = false;         // recompute views whose outputs exist
  bool timm054_stem = false;      // no activation after the backbone stem (timm 0.5.4 behaviour)
  int depth_chunk = 0;            // warp this many depth planes at a time (0 = automatic)
  bool bf16 = false;              // bfloat16 inference on CPU (IGEVMVSOptions.bf16); off = float32
  double adaptive_threshold = 0;  // > 0: stop the GRU loop when the mean |update| < this many depth
                                  //   samples (IGEVMVSOptions.adaptive_threshold); 0 = all iterations
  bool Check() const;
};

struct ViewDepthResult {
  std::string name;
  std::string status;             // "done", "skipped (exists)", "failed: <why>"
  double seconds = 0;             // compute time; for a skipped view, what the earlier run's summary says (0 if none)
  double depth_min = 0, depth_max = 0;
  double valid_fraction = 0;      // fraction of pixels with a depth inside [depth_min, depth_max]
  double mean_confidence = 0;
  int width = 0, height = 0;      // depth-map size
  int iterations_run = 0;         // GRU iterations run (below `iterations` only in adaptive mode); for a
                                  // skipped view, the earlier run's summary's figure (0 if none)
};

// This process's share of the problems in a job of several processes (cluster/mpi_world.h). Rank 0
// prepares the output folder (stale temporaries, pair.txt) and then all ranks meet at `barrier`;
// each rank runs the problems it owns and keeps its summary in depth_summary.rank<r>.json
// (depth_summary.h), which the caller merges. The default is one process that runs everything.
struct DepthWorkShare {
  int rank = 0;
  int num_ranks = 1;
  std::vector<int> owner;          // owning rank of each problem (empty: this process owns all)
  std::function<void()> barrier;   // meeting point of all ranks (empty: none)
};

// Runs the problems of `scene` that `share` gives this process; returns one result per problem run
// (in problem order). Throws only for problems that concern every view (weights missing or not
// loadable, bad options, output folder not writable).
std::vector<ViewDepthResult> RunDepthEstimation(const MvsScene& scene, const std::string& out_dir,
                                                const DepthEstimatorOptions& options,
                                                const DepthWorkShare& share = {});

}  // namespace igev::mvs
