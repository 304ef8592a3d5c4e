// igev_eval_cloud: scores a reconstructed point cloud against a ground-truth cloud in the same frame
// (eval/cloud_eval.h): precision, recall and F-score at each --threshold, as the Tanks and Temples and
// ETH3D benchmarks report them, plus accuracy and completeness means and medians. Prints the table
// (markdown) and, with --out, writes cloud_eval.md and cloud_eval.json there, and the two clouds
// coloured by their distances (pred_error.ply, gt_error.ply).
//
//   igev_eval_cloud --pred aligned/fused_aligned.ply --gt scene/gt_points.ply --threshold 0.01,0.02,0.05
//
// Both clouds must be in the same frame and units (igev_align moves a COLMAP cloud into a reference
// frame). Exit status 1 on bad input (the message names the file).
#include <CLI/CLI.hpp>
#include <algorithm>
#include <cstdlib>
#include <iostream>

#include "apps/app_util.h"
#include "eval/cloud_eval.h"
#include "io/base/logging.h"

int main(int argc, char** argv) {
  igev::eval::CloudEvalOptions options;
  std::string pred, gt, out;
  CLI::App app{"Point cloud against a ground-truth cloud: precision, recall, F-score, accuracy, completeness"};
  app.add_option("--pred", pred, "reconstructed cloud (PLY)")->required();
  app.add_option("--gt", gt, "ground-truth cloud (PLY), same frame and units")->required();
  app.add_option("--threshold", options.thresholds, "distance thresholds, comma-separated (ground-truth units)")
      ->delimiter(',')
      ->required();
  app.add_option("--resolution", options.resolution,
                 "thin both clouds to this point spacing first (greedy radius thinning; 0 = none)")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--out", out, "folder for cloud_eval.md and cloud_eval.json");
  app.add_option("--threads", options.num_threads, "worker threads")->check(CLI::PositiveNumber);
  bool no_clouds = false;
  app.add_flag("--no-error-clouds", no_clouds,
               "with --out, do not write pred_error.ply / gt_error.ply (coloured white -> red at the largest threshold)");
  CLI11_PARSE(app, argc, argv);
  return igev::apps::RunReportingErrors("igev_eval_cloud", [&] {
    igev::eval::CloudEvalDetails details;
    const igev::eval::CloudEvalMetrics metrics = igev::eval::EvaluateCloudFiles(pred, gt, options, &details);
    std::cout << igev::eval::FormatCloudEvalMarkdown(metrics, pred, gt) << std::flush;
    if (!out.empty()) {
      igev::eval::WriteCloudEvalReport(out, metrics, pred, gt, options);
      LOG_INFO << "Wrote " << out << "/cloud_eval.md and cloud_eval.json";
      if (!no_clouds) {
        const double saturation = *std::max_element(options.thresholds.begin(), options.thresholds.end());
        igev::eval::WriteCloudErrorClouds(out, details, saturation);
        LOG_INFO << "Wrote " << out << "/pred_error.ply and gt_error.ply (red at " << saturation << " and beyond)";
      }
    }
    return EXIT_SUCCESS;
  });
}
