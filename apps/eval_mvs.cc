// igev_eval_mvs: depth of real multi-view images against ground truth. Runs IGEV-MVS on rectified
// multi-baseline sets (io/multibaseline.h: Middlebury's tsukuba row, the 2003 nine-view sequences,
// igev_synth --kind multibaseline) through the same path as `igev_mvs depth`, with OpenCV SGBM and
// IGEV-Stereo on the nearest pair beside it, and scores the reference view as disparity per step
// and as depth (eval/multiview_eval.h). Writes mvs_eval.{md,csv,json} and error maps to --out.
//
//   igev_eval_mvs --set ../shared/data/middlebury-tsukuba-5view --out eval_tsukuba
//   igev_eval_mvs --set teddy --set cones --views 5 --method mvs,sgbm --out eval_2003
//
// Exit codes: 0 every (set, method) scored, 2 some failed (see the tables), 1 an error stopped the run.
#include <CLI/CLI.hpp>

#include <cstdlib>
#include <iostream>
#include <memory>
#include <sstream>

#include <opencv2/imgproc.hpp>

#include "apps/app_util.h"
#include "apps/igev_stereo_method.h"
#include "eval/multiview_eval.h"
#include "eval/sgbm.h"
#include "io/base/check.h"
#include "io/checkpoint/torch_archive.h"
#include "io/base/file_util.h"
#include "io/base/logging.h"
#include "io/depth_io.h"
#include "mvs/pipeline/depth_estimator.h"
#include "mvs/pipeline/depth_outputs.h"
#include "mvs/pipeline/mvs_scene.h"
#include "report/report.h"

namespace {

using namespace igev;

// IGEV-MVS on the set's views as calibrated cameras (mvs::MultiBaselineScene), through
// mvs::RunDepthEstimation as `igev_mvs depth` runs it; the depth map is brought to the image size
// (bilinear) and turned into disparity per step, focal / z.
class IgevMvsMethod : public eval::MultiViewMethod {
 public:
  explicit IgevMvsMethod(const mvs::DepthEstimatorOptions& options) : options_(options) {}
  std::string name() const override { return "igev-mvs"; }
  std::string description() const override {
    std::ostringstream s;
    s << "IGEV-MVS weights=" << options_.weights << " views=" << options_.num_views
      << " iterations=" << options_.iterations << " working size ";
    if (options_.width > 0) {
      s << options_.width << "x" << options_.height;
    } else {
      s << "longer side <= " << options_.max_image_size;
      if (options_.input_scale != 1.0) s << " times " << options_.input_scale;
    }
    s << ", sources nearest first";
    return s.str();
  }
  cv::Mat Compute(const io::MultiBaselineSet& set, const eval::MultiViewContext& context) override {
    THROW_CHECK(!context.work_dir.empty()) << "igev-mvs needs a work folder (--out)";
    const mvs::MvsScene scene = mvs::MultiBaselineScene(set, context.focal, context.focal / context.max_disparity,
                                                        context.focal / context.min_disparity);
    mvs::DepthEstimatorOptions options = options_;
    options.overwrite = true;
    const auto results = mvs::RunDepthEstimation(scene, context.work_dir, options);
    THROW_CHECK(results.size() == 1) << "expected one depth map";
    if (results[0].status.rfind("failed", 0) == 0) throw Error(results[0].status);
    const std::string& name = scene.views[set.reference].name;
    cv::Mat depth = io::ReadPfm(mvs::MakeViewOutputPaths(context.work_dir, name).depth_pfm);
    if (depth.size() != set.image_size) cv::resize(depth, depth, set.image_size, 0, 0, cv::INTER_LINEAR);
    cv::Mat disparity(depth.size(), CV_32FC1);
    for (int y = 0; y < depth.rows; ++y) {
      for (int x = 0; x < depth.cols; ++x) {
        const float z = depth.at<float>(y, x);
        disparity.at<float>(y, x) = z > 0 ? static_cast<float>(context.focal / z) : 0.0f;
      }
    }
    return disparity;
  }

 private:
  mvs::DepthEstimatorOptions options_;
};

std::vector<std::string> SplitComma(const std::string& s) {
  std::vector<std::string> out;
  std::stringstream in(s);
  std::string item;
  while (std::getline(in, item, ',')) {
    if (!item.empty()) out.push_back(item);
  }
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  eval::MultiViewEvalOptions options;
  mvs::DepthEstimatorOptions depth;
  stereo::StereoMatcherOptions stereo_options;
  eval::SgbmOptions sgbm;
  std::string methods_flag = "mvs,sgbm,stereo", stereo_weights;
  double stereo_scale = 0;
  bool no_maps = false;

  CLI::App app{"Score IGEV-MVS, SGBM and IGEV-Stereo on rectified multi-view sets with ground truth"};
  app.add_option("--set", options.sets, "Set folder (repeatable): tsukuba row or Middlebury 2003 nine-view layout")
      ->required();
  app.add_option("--layout", options.set_options.layout, "auto | tsukuba | middlebury2003")
      ->check(CLI::IsMember({"auto", "tsukuba", "middlebury2003"}));
  app.add_option("--reference", options.set_options.reference,
                 "Reference view index (0 = leftmost; default: the first view with ground truth)");
  app.add_option("--disparity-scale", options.set_options.disparity_scale,
                 "8-bit ground truth: disparity per step = value / this (default 16, both Middlebury layouts)");
  app.add_option("--mask", options.mask_path, "Evaluate only where this image is non-zero (one set only)");
  app.add_option("--focal", options.context.focal, "Focal length of the cameras built for IGEV-MVS (pixels)")
      ->check(CLI::PositiveNumber);
  app.add_option("--min-disparity", options.context.min_disparity,
                 "Smallest disparity per step searched: depth_max = focal / this (not from the ground truth)")
      ->check(CLI::PositiveNumber);
  app.add_option("--max-disparity", options.context.max_disparity,
                 "Largest disparity per step searched: depth_min = focal / this; also SGBM's range")
      ->check(CLI::PositiveNumber);
  app.add_option("--method", methods_flag, "Comma-separated: mvs, sgbm, stereo");
  app.add_option("--weights", depth.weights, "IGEV-MVS checkpoint (default: the shipped model)");
  app.add_option("--views", depth.num_views, "IGEV-MVS views per call: reference + nearest sources")
      ->check(CLI::Range(2, 11));
  app.add_option("--iters", depth.iterations, "GRU iterations of both networks")->check(CLI::Range(1, 1000));
  app.add_option("--max-image-size", depth.max_image_size, "IGEV-MVS: longer side of the working size");
  app.add_option("--width", depth.width, "IGEV-MVS: explicit working width (multiple of 32)");
  app.add_option("--height", depth.height, "IGEV-MVS: explicit working height (multiple of 32)");
  depth.input_scale = 0;  // the checkpoint's recommendation unless given
  app.add_option("--scale", depth.input_scale,
                 "IGEV-MVS: working size times this (default: the checkpoint's recommendation, else 1)")
      ->check(CLI::Range(0.01, 4.0));
  app.add_option("--stereo-weights", stereo_weights, "IGEV-Stereo checkpoint (default: the shipped model)");
  app.add_option("--stereo-scale", stereo_scale,
                 "IGEV-Stereo on the pair resized by this factor (default: the checkpoint's recommendation, else 1)")
      ->check(CLI::Range(0.01, 4.0));
  app.add_option("--threads", depth.num_threads, "CPU threads (0: all cores)");
  app.add_option("--out", options.out_dir, "Output folder for tables, maps and the networks' work files")->required();
  app.add_flag("--no-maps", no_maps, "Write the tables only");
  CLI11_PARSE(app, argc, argv);
  options.write_maps = !no_maps;

  return apps::RunReportingErrors("igev_eval_mvs", [&] {
    std::vector<std::unique_ptr<eval::StereoMethod>> stereo_methods;
    std::vector<std::unique_ptr<eval::MultiViewMethod>> owned;
    for (const std::string& m : SplitComma(methods_flag)) {
      if (m == "mvs") {
        if (depth.weights.empty()) depth.weights = apps::DefaultModelPath("igev_mvs");
        if (depth.weights.empty()) throw Error("no --weights given and no shipped IGEV-MVS model in " + apps::DefaultModelDir());
        if (depth.input_scale <= 0) depth.input_scale = ckpt::RecommendedInputScale(depth.weights);
        owned.push_back(std::make_unique<IgevMvsMethod>(depth));
      } else if (m == "sgbm") {
        stereo_methods.push_back(std::make_unique<eval::SgbmStereoMethod>(sgbm, io::StereoDataset::kMiddlebury2001));
        owned.push_back(std::make_unique<eval::NearestPairMethod>(stereo_methods.back().get(), "sgbm"));
      } else if (m == "stereo") {
        stereo_options.weights = stereo_weights.empty() ? apps::DefaultModelPath("igev_stereo") : stereo_weights;
        if (stereo_options.weights.empty()) {
          throw Error("no --stereo-weights given and no shipped IGEV-Stereo model in " + apps::DefaultModelDir());
        }
        stereo_options.iterations = depth.iterations;
        stereo_options.num_threads = depth.num_threads;
        stereo_options.input_scale = stereo_scale > 0 ? stereo_scale : ckpt::RecommendedInputScale(stereo_options.weights);
        stereo_methods.push_back(std::make_unique<apps::IgevStereoMethod>(stereo_options));
        owned.push_back(std::make_unique<eval::NearestPairMethod>(stereo_methods.back().get(), "igev-stereo"));
      } else {
        throw Error("--method: unknown method '" + m + "' (mvs, sgbm, stereo)");
      }
    }
    std::vector<eval::MultiViewMethod*> methods;
    for (auto& m : owned) methods.push_back(m.get());
    const eval::MultiViewEvalReport report = eval::RunMultiViewEval(options, methods);
    std::cout << eval::MultiViewReportMarkdown(report);
    // report.html beside the tables (sortable, with the error maps); a view of them, so a failure warns.
    try {
      igev::report::EvalReportOptions page;
      page.dir = options.out_dir;
      igev::report::WriteMvsEvalReport(page);
    } catch (const Error& e) {
      LOG_WARNING << "no report.html: " << e.what();
    }
    LOG_INFO << "Tables, maps and report.html written to " << options.out_dir;
    if (report.num_failed > 0) {
      LOG_ERROR << report.num_failed << " (set, method) evaluations failed (see the tables)";
      return 2;
    }
    return EXIT_SUCCESS;
  });
}
