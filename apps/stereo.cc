// igev_stereo: disparity (and depth, point clouds) from rectified stereo pairs with IGEV-Stereo.
//
//   igev_stereo --left L.png --right R.png --out DIR [--calib calib.txt | --focal F --baseline B]
//   igev_stereo --left image_2/ --right image_3/ --out DIR            folders: pairs by file name
//   igev_stereo --left 'mb/*/im0.png' --right 'mb/*/im1.png' --calib auto --out DIR   glob patterns
//
// Outputs per pair in DIR: <name>_disp.pfm, <name>_disp.png (16-bit, KITTI: d·256),
// <name>_disp_color.png, and with a calibration <name>_depth.pfm and <name>_cloud.ply
// (see stereo/stereo_runner.h). The preprocessing is the authors' demo_imgs.py.
#include <CLI/CLI.hpp>

#include <cstdlib>
#include <iostream>

#include "apps/app_util.h"
#include "io/base/check.h"
#include "io/checkpoint/torch_archive.h"
#include "io/base/logging.h"
#include "io/base/progress.h"
#include "stereo/stereo_runner.h"

int main(int argc, char** argv) {
  using namespace igev;
  CLI::App app{"IGEV-Stereo: disparity, depth and point clouds from rectified stereo pairs"};
  stereo::StereoRunOptions options;
  bool no_pfm = false, no_png16 = false, no_color = false, no_depth = false, no_cloud = false;
  app.add_option("--left", options.left, "Left image, folder of left images, or glob pattern (quote it)")->required();
  app.add_option("--right", options.right, "Right image, folder, or glob pattern (same kind as --left)")->required();
  app.add_option("--out", options.output_dir, "Output folder")->required();
  app.add_option("--weights", options.matcher.weights,
                 "IGEV-Stereo checkpoint: the authors' .pth or ours (default: the project's shipped model)");
  app.add_option("--iters", options.matcher.iterations, "GRU iterations (authors' demo: 32; KITTI submission: 16)")
      ->check(CLI::Range(1, 1000));
  app.add_option("--max-disp", options.matcher.max_disp,
                 "Maximum disparity of the cost volume in input pixels, scaled with --scale (multiple of 32)");
  app.add_option("--device", options.matcher.device, "cpu | cuda | cuda:N");
  app.add_option("--threads", options.matcher.num_threads, "CPU threads (0: all cores)");
  app.add_flag("--bf16", options.matcher.bf16,
               "bfloat16 inference on CPU for the 2-D convolutions and the GRU (faster where the CPU has AVX512-BF16; "
               "small disparity differences)");
  app.add_option("--adaptive-threshold", options.matcher.adaptive_threshold,
                 "Stop the GRU iterations once the mean |update| falls below this many pixels (after 4 iterations; "
                 "0 = always --iters)")
      ->check(CLI::NonNegativeNumber);
  double scale = 0;
  app.add_option("--scale", scale,
                 "Run the network on the pair resized by this factor and resize the disparity back (default: the "
                 "checkpoint's recommendation, 2 for the shipped model, 1 for the authors'; 1 = the authors' path, "
                 "no resampling; 0.5 for large images on a CPU)")
      ->check(CLI::Range(0.01, 4.0));
  app.add_option("--calib", options.calib,
                 "Middlebury calib.txt for depth and point clouds, or 'auto' (calib.txt beside each left image)");
  app.add_option("--focal", options.focal, "Focal length in pixels (with --baseline, instead of --calib)");
  app.add_option("--baseline", options.baseline, "Baseline, in the unit wanted for depth (with --focal)");
  app.add_option("--doffs", options.doffs, "x-offset of the principal points cx1 - cx0 (with --focal)");
  app.add_option("--cx", options.cx, "Principal point x for the point cloud (default: image centre)");
  app.add_option("--cy", options.cy, "Principal point y for the point cloud (default: image centre)");
  app.add_flag("--no-pfm", no_pfm, "Do not write <name>_disp.pfm");
  app.add_flag("--no-png16", no_png16, "Do not write the 16-bit <name>_disp.png");
  app.add_flag("--no-color", no_color, "Do not write <name>_disp_color.png");
  app.add_flag("--no-depth", no_depth, "Do not write <name>_depth.pfm");
  app.add_flag("--no-cloud", no_cloud, "Do not write <name>_cloud.ply");
  CLI11_PARSE(app, argc, argv);
  options.write_pfm = !no_pfm;
  options.write_png16 = !no_png16;
  options.write_color = !no_color;
  options.write_depth = !no_depth;
  options.write_cloud = !no_cloud;
  return igev::apps::RunReportingErrors("igev_stereo", [&] {
    Timer timer;
    if (options.matcher.weights.empty()) {
      options.matcher.weights = apps::DefaultModelPath("igev_stereo");
      if (options.matcher.weights.empty()) {
        throw Error("no --weights given and no shipped default IGEV-Stereo model found (looked for igev_stereo.pth/.ckpt in " +
                    apps::DefaultModelDir() + "); pass --weights <checkpoint>");
      }
      LOG_INFO << "Using the default model " << options.matcher.weights;
    }
    // Without --scale, the checkpoint's recommended input scale (the shipped model's: 2).
    options.matcher.input_scale = scale > 0 ? scale : ckpt::RecommendedInputScale(options.matcher.weights);
    if (scale <= 0 && options.matcher.input_scale != 1.0) {
      LOG_INFO << "Input scale " << options.matcher.input_scale << ", as the checkpoint recommends (--scale 1: the "
               << "input size, faster)";
    }
    const auto results = stereo::RunStereo(options);
    LOG_INFO << results.size() << " pair(s) done in " << FormatDuration(timer.ElapsedSeconds()) << ", outputs in "
             << options.output_dir;
    return EXIT_SUCCESS;
  });
}
