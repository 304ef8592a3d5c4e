// igev_eval_stereo: scores stereo methods on a benchmark folder with the authors' evaluate_stereo.py
// metrics (and the official KITTI D1), always with OpenCV SGBM beside the network so every report
// has a classical peer. Writes stereo_eval.{md,csv,json}, error maps and disparity PNGs to --out and
// prints the markdown tables.
//
//   igev_eval_stereo --dataset middlebury2014 --root ../shared/data/middlebury2014-Q --out eval_mb
//   igev_eval_stereo --dataset kitti --root ../shared/data/kitti2015 --method both --iters 16 --out eval_kitti
//   igev_eval_stereo --dataset eth3d --root ../shared/data/eth3d-two-view --method sgbm --out eval_eth3d
//
// Exit codes: 0 every pair scored, 2 some (pair, method) failed (see the tables), 1 an error stopped
// the run (bad arguments, no pairs, unwritable output).
#include <CLI/CLI.hpp>

#include <cstdlib>
#include <iostream>
#include <memory>

#include "apps/app_util.h"
#include "eval/stereo_metrics_run.h"
#include "io/base/check.h"
#include "io/checkpoint/torch_archive.h"
#include "io/base/logging.h"
#include "report/report.h"

#include "apps/igev_stereo_method.h"

int main(int argc, char** argv) {
  using namespace igev;
  eval::StereoEvalOptions options;
  eval::SgbmOptions sgbm;
  std::string dataset, method = "both", sgbm_mode = eval::SgbmModeName(sgbm.mode);
  double max_disp = 0;
  bool no_maps = false, no_fill = false, gray = false;
  stereo::StereoMatcherOptions igev_options;
  std::string weights;
  int iters = 32, threads = 0;
  double igev_scale = 0;  // 0: the checkpoint's recommendation
  int igev_max_disp = 192;
  std::string device = "cpu";

  CLI::App app{"Stereo benchmark evaluation (EPE, bad-1/2/3/4, D1) of IGEV-Stereo and OpenCV SGBM"};
  app.add_option("--dataset", dataset, "kitti | middlebury2014 | middlebury2001 (2001-2006 PNG sets) | eth3d | sceneflow")
      ->required()
      ->check(CLI::IsMember({"kitti", "middlebury2014", "middlebury2001", "eth3d", "sceneflow"}));
  app.add_option("--root", options.root, "Dataset folder (layouts: io/stereo_datasets.h)")->required();
  app.add_option("--method", method, "sgbm | igev | both (igev always runs with sgbm beside it)")
      ->check(CLI::IsMember({"sgbm", "igev", "both"}));
  app.add_option("--out", options.out_dir, "Output folder for the tables and maps (default: print only)");
  app.add_option("--weights", weights, "IGEV-Stereo checkpoint (default: the project's shipped model)");
  app.add_option("--iters", iters, "IGEV GRU iterations (evaluate_stereo.py: 32; KITTI submission: 16)")
      ->check(CLI::Range(1, 1000));
  app.add_option("--device", device, "IGEV device: cpu | cuda | cuda:N");
  app.add_option("--scale", igev_scale,
                 "IGEV on the pair resized by this factor, disparity resized back (default: the checkpoint's "
                 "recommendation, 2 for the shipped model; 1 = the authors' path)")
      ->check(CLI::Range(0.01, 4.0));
  app.add_option("--igev-max-disp", igev_max_disp,
                 "IGEV cost-volume range in input pixels, scaled with --scale (multiple of 32; the authors' "
                 "--max_disp 192)");
  app.add_option("--threads", threads, "IGEV CPU threads (0: all cores)");
  app.add_option("--max-pairs", options.max_pairs, "Evaluate only the first N pairs (0: all)");
  app.add_option("--pairs", options.only_pairs, "Evaluate only these pairs (names as in the tables)")->delimiter(',');
  app.add_option("--max-gt-disp", options.metrics.max_gt_disparity,
                 "Evaluate only |gt| < this (evaluate_stereo.py: 192; <= 0: no cap)");
  app.add_option("--error-clip", options.error_clip_px, "Error-map colour saturation, px (default 5)");
  app.add_flag("--no-maps", no_maps, "Write the tables only, no PNG maps");
  app.add_flag("--allow-missing-masks", "Evaluate pairs without their occlusion masks on all pixels only");
  app.add_option("--sceneflow-pass", options.dataset_options.sceneflow_pass, "frames_finalpass | frames_cleanpass");
  app.add_option("--middlebury-split", options.dataset_options.middlebury_split, "MiddEval3 split Q | H | F");
  app.add_option("--middlebury2005-scale", options.dataset_options.middlebury2005_scale,
                 "Middlebury 2005/2006 GT divisor (0: from the image width; half size = 2)");
  // SGBM configuration (defaults: the tuned one of eval/sgbm.h; change only to re-tune).
  app.add_option("--max-disp", max_disp, "SGBM maximum disparity for every pair (default: the dataset's)");
  app.add_option("--sgbm-num-disp", sgbm.num_disparities, "SGBM numDisparities (multiple of 16; 0: per pair)");
  app.add_option("--sgbm-block-size", sgbm.block_size, "SGBM blockSize (odd)");
  app.add_option("--sgbm-mode", sgbm_mode, "SGBM mode: sgbm | hh | 3way | hh4")
      ->check(CLI::IsMember({"sgbm", "hh", "3way", "hh4"}));
  app.add_option("--sgbm-p1", sgbm.p1_factor, "P1 = this * cn * blockSize^2");
  app.add_option("--sgbm-p2", sgbm.p2_factor, "P2 = this * cn * blockSize^2");
  app.add_option("--sgbm-uniqueness", sgbm.uniqueness_ratio, "SGBM uniquenessRatio (%)");
  app.add_option("--sgbm-speckle-window", sgbm.speckle_window_size, "SGBM speckleWindowSize (0: off)");
  app.add_option("--sgbm-speckle-range", sgbm.speckle_range, "SGBM speckleRange (px)");
  app.add_option("--sgbm-disp12", sgbm.disp12_max_diff, "SGBM disp12MaxDiff (px; < 0: off)");
  app.add_option("--sgbm-prefilter-cap", sgbm.pre_filter_cap, "SGBM preFilterCap");
  app.add_flag("--sgbm-gray", gray, "Match grey images (cn = 1) instead of RGB");
  app.add_option("--sgbm-scale", sgbm.input_scale, "SGBM on the pair resized by this factor (1 = the input size)")
      ->check(CLI::Range(0.01, 4.0));
  app.add_flag("--sgbm-no-fill", no_fill, "Leave SGBM's invalid pixels unfilled (they count as wrong)");
  CLI11_PARSE(app, argc, argv);
  options.write_maps = !no_maps;
  options.dataset_options.require_masks = app.count("--allow-missing-masks") == 0;
  sgbm.use_color = !gray;
  sgbm.fill_invalid = !no_fill;

  return igev::apps::RunReportingErrors("igev_eval_stereo", [&] {
    options.dataset = io::ParseStereoDataset(dataset);
    sgbm.mode = eval::ParseSgbmMode(sgbm_mode);
    std::vector<std::unique_ptr<eval::StereoMethod>> owned;
    owned.push_back(std::make_unique<eval::SgbmStereoMethod>(sgbm, options.dataset, max_disp));
    if (method != "sgbm") {
      igev_options.weights = weights.empty() ? apps::DefaultModelPath("igev_stereo") : weights;
      if (igev_options.weights.empty()) {
        throw Error("no --weights given and no shipped default IGEV-Stereo model found in " + apps::DefaultModelDir() +
                    "; pass --weights <checkpoint>");
      }
      igev_options.iterations = iters;
      igev_options.device = device;
      igev_options.num_threads = threads;
      igev_options.input_scale =
          igev_scale > 0 ? igev_scale : ckpt::RecommendedInputScale(igev_options.weights);
      igev_options.max_disp = igev_max_disp;
      owned.push_back(std::make_unique<apps::IgevStereoMethod>(igev_options));
    }
    std::vector<eval::StereoMethod*> methods;
    for (auto& m : owned) methods.push_back(m.get());
    const eval::StereoEvalReport report = eval::RunStereoEval(options, methods);
    std::cout << eval::StereoReportMarkdown(report);
    if (!options.out_dir.empty()) {
      // report.html beside the tables (sortable, with the error maps); a view of them, so a failure warns.
      try {
        igev::report::EvalReportOptions page;
        page.dir = options.out_dir;
        igev::report::WriteStereoEvalReport(page);
      } catch (const Error& e) {
        LOG_WARNING << "no report.html: " << e.what();
      }
      LOG_INFO << "Tables, maps and report.html written to " << options.out_dir;
    }
    if (report.num_failed > 0) {
      LOG_ERROR << report.num_failed << " (pair, method) evaluations failed (see the tables)";
      return 2;
    }
    return EXIT_SUCCESS;
  });
}
