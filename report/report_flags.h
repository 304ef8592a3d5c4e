// Command-line flags of the workspace report, shared by `igev_mvs report` / `igev_mvs run` and
// `igev_report workspace` (header-only; the apps link CLI11).
#pragma once

#include <CLI/CLI.hpp>

#include "report/report.h"

namespace igev::report {

// The budgets and options of WorkspaceReportOptions (not --workspace, which each command names).
// With `with_aligned`, also --aligned.
inline void AddWorkspaceReportFlags(CLI::App* cmd, WorkspaceReportOptions* o, bool with_aligned = true) {
  if (with_aligned) {
    cmd->add_option("--aligned", o->aligned_dir,
                    "Folder of igev_align / igev_eval_cloud outputs (alignment.json, cloud_eval.json, pred_error.ply) "
                    "for the report (default: <workspace>/aligned when it exists)");
  }
  cmd->add_option("--report-max-points", o->max_cloud_points,
                  "Report: fused points shown, the cloud thinned by a voxel grid above it (10 bytes a point, 13.3 "
                  "after base64)")
      ->check(CLI::PositiveNumber);
  cmd->add_option("--report-max-error-points", o->max_error_points, "Report: points of pred_error.ply shown")
      ->check(CLI::PositiveNumber);
  cmd->add_option("--report-max-sparse-points", o->max_sparse_points, "Report: COLMAP points shown")
      ->check(CLI::PositiveNumber);
  cmd->add_option("--report-max-mesh-triangles", o->max_mesh_triangles,
                  "Report: largest mesh embedded for viewing on request (0: none)")
      ->check(CLI::NonNegativeNumber);
  cmd->add_option("--report-thumbnail-size", o->thumbnail_size, "Report: longer side of the gallery thumbnails (px)")
      ->check(CLI::Range(16, 4096));
}

}  // namespace igev::report
