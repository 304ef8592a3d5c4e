// igev_align: aligns a COLMAP reconstruction to a benchmark's reference cameras with a robust
// Sim(3), moves point clouds / meshes / the sparse model into the reference frame, and writes a
// JSON + markdown report of the camera errors.
//
//   igev_align --model ws --reference templeR_par.txt --apply-to ws/fused.ply --out ws/aligned
#include <CLI/CLI.hpp>
#include <cstdlib>
#include <iostream>

#include "apps/app_util.h"
#include "eval/alignment/align.h"

int main(int argc, char** argv) {
  igev::align::AlignOptions options;
  std::string reference_format = "auto";
  std::string loss = igev::align::RobustLossName(options.estimation.loss);
  bool no_model = false;

  CLI::App app{"Align a COLMAP reconstruction to reference cameras (Sim(3): Umeyama + robust Ceres refinement)"};
  app.add_option("--model", options.model_path, "COLMAP model folder or workspace (sparse/ or sparse/0)")->required();
  app.add_option("--reference", options.reference_path,
                 "reference cameras: *_par.txt (Middlebury) | cams folder (DTU/MVSNet) | COLMAP model | "
                 "folder of *.camera (Strecha)")
      ->required();
  app.add_option("--reference-format", reference_format, "auto, par, mvsnet, colmap or strecha")
      ->check(CLI::IsMember({"auto", "par", "mvsnet", "colmap", "strecha"}));
  app.add_option("--apply-to", options.apply_to, "PLY point clouds or meshes to move into the reference frame");
  app.add_option("--out", options.output_dir, "output folder (aligned model, *_aligned.ply, alignment.json/.md)");
  app.add_flag("--no-model-output", no_model, "do not write the aligned sparse model");
  app.add_option("--icp-gt", options.icp_gt_path,
                 "ground-truth points (PLY): refine with point-to-plane ICP of the first --apply-to cloud");
  app.add_option("--icp-max-distance", options.icp.max_correspondence_distance,
                 "ICP correspondence distance, reference units (0 = 1% of the GT bounding-box diagonal)");
  app.add_option("--icp-voxel", options.icp.voxel_size, "ICP voxel downsampling, reference units (0 = none)");
  app.add_option("--loss", loss, "robust loss: cauchy, huber or none")
      ->check(CLI::IsMember({"cauchy", "huber", "none"}));
  app.add_option("--center-loss-scale", options.estimation.center_loss_scale,
                 "robust loss scale of centre residuals, fraction of the scene size");
  app.add_option("--rotation-weight", options.estimation.rotation_weight,
                 "weight of the rotation term (scene sizes per radian; 0 = centres only)");
  app.add_option("--outlier-factor", options.estimation.outlier_factor,
                 "a camera is an outlier above this multiple of the median error");
  CLI11_PARSE(app, argc, argv);

  return igev::apps::RunReportingErrors("igev_align", [&] {
    options.reference_format = igev::align::ReferenceFormatFromName(reference_format);
    options.estimation.loss = igev::align::RobustLossFromName(loss);
    options.write_model = !no_model;
    const igev::align::AlignResult result = igev::align::AlignReconstruction(options);
    std::cout << igev::align::AlignmentReportMarkdown(result);
    for (const auto& file : result.written_files) std::cout << "wrote " << file << "\n";
    return EXIT_SUCCESS;
  });
}
