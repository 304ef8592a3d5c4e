// igev_eval_depth: scores depth maps against ground-truth depth maps of the same views
// (eval/depth_map_eval.h): abs-rel and the share of pixels within relative thresholds, per view and
// pooled, and with confidence maps the share a confidence limit keeps and how right the kept ones are.
// Prints the table (markdown) and, with --out, writes depth_eval.md/.csv/.json and error/<view>.png.
//
//   igev_mvs depth --dtu scene --out run
//   igev_eval_depth --pred run/depth_maps --gt scene/depth_gt --confidence run/confidence_maps --out run/depth_eval
//
// Exit status 1 on bad input (the message names the file).
#include <CLI/CLI.hpp>
#include <cstdlib>
#include <iostream>

#include "apps/app_util.h"
#include "eval/depth_map_eval.h"
#include "io/base/logging.h"

int main(int argc, char** argv) {
  igev::eval::DepthMapEvalOptions options;
  std::string pred, gt, confidence, out;
  CLI::App app{"Depth maps against ground-truth depth maps: abs-rel and shares within relative thresholds"};
  app.add_option("--pred", pred, "folder of predicted depth maps (.pfm or COLMAP .bin, named as the ground truth)")
      ->required();
  app.add_option("--gt", gt, "folder of ground-truth depth maps (.pfm or .bin; 0 = no ground truth)")->required();
  app.add_option("--confidence", confidence, "folder of confidence maps (same names), for --min-confidence");
  app.add_option("--min-confidence", options.min_confidence,
                 "also score the pixels of confidence above this (default 0.9 with --confidence, 0 = off)")
      ->check(CLI::Range(0.0, 0.999));
  app.add_option("--threshold", options.relative_thresholds, "relative depth thresholds, comma-separated")
      ->delimiter(',');
  app.add_option("--error-clip", options.error_clip_percent, "error maps: relative error (%) shown as the top colour")
      ->check(CLI::PositiveNumber);
  app.add_option("--out", out, "folder for depth_eval.md/.csv/.json and error/");
  bool no_maps = false;
  app.add_flag("--no-maps", no_maps, "with --out, write the tables only");
  CLI11_PARSE(app, argc, argv);
  if (!confidence.empty() && app.count("--min-confidence") == 0) options.min_confidence = 0.9;
  options.write_maps = !no_maps;
  return igev::apps::RunReportingErrors("igev_eval_depth", [&] {
    const igev::eval::DepthMapEvalReport report = igev::eval::EvaluateDepthMapFolders(pred, gt, confidence, options, out);
    std::cout << igev::eval::DepthMapReportMarkdown(report) << std::flush;
    if (!out.empty()) {
      LOG_INFO << "Wrote " << out << "/depth_eval.md, depth_eval.csv, depth_eval.json";
    }
    return EXIT_SUCCESS;
  });
}
