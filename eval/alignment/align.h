// Aligning a reconstruction (COLMAP sparse model, arbitrary frame and scale) to a benchmark's
// reference cameras, then moving its products (sparse model, fused clouds, meshes) into the
// reference frame and reporting how well the cameras agree.
//
//   igev::align::AlignOptions options;
//   options.model_path = "ws/sparse/0";            // or the workspace
//   options.reference_path = "templeR_par.txt";    // par file | cams dir | COLMAP model | Strecha dir
//   options.apply_to = {"ws/fused.ply"};
//   options.output_dir = "ws/aligned";
//   const igev::align::AlignResult result = igev::align::AlignReconstruction(options);
//
// Outputs in output_dir (all written atomically): sparse/{cameras,images,points3D}.bin (the aligned
// model), <stem>_aligned.ply per apply_to file, alignment.json and alignment.md (the report).
#pragma once

#include <string>
#include <vector>

#include "eval/alignment/icp.h"
#include "eval/alignment/reference_cameras.h"
#include "eval/alignment/sim3.h"
#include "io/colmap_model.h"

namespace igev::align {

// Pairs the model's registered images with the reference cameras by MatchKey
// (reference_cameras.h). Unmatched names on either side are returned (may be null). Throws
// DataError naming `reference_source` if two reference cameras share a key or no name matches.
std::vector<CameraCorrespondence> MatchCameras(const io::SparseModel& model,
                                               const std::vector<ReferenceCamera>& reference,
                                               const std::string& reference_source,
                                               std::vector<std::string>* unmatched_model = nullptr,
                                               std::vector<std::string>* unmatched_reference = nullptr);

struct AlignOptions {
  // COLMAP model folder, or a workspace with sparse/ or sparse/0 (io::ReadSparseModel).
  std::string model_path;
  // Reference cameras (see ReadReferenceCameras) and their format (kAuto: detect).
  std::string reference_path;
  ReferenceFormat reference_format = ReferenceFormat::kAuto;
  // PLY point clouds or meshes (a PLY with faces is a mesh) to move into the reference frame.
  std::vector<std::string> apply_to;
  // Output folder; "" writes nothing (the result is only returned). Required with apply_to.
  std::string output_dir;
  // Write the aligned sparse model to output_dir/sparse.
  bool write_model = true;
  // Ground-truth points (PLY) for an ICP refinement of the first apply_to point cloud; "" = no ICP.
  std::string icp_gt_path;
  Sim3EstimationOptions estimation;
  IcpOptions icp;

  bool Check() const;
};

struct AlignResult {
  std::string model_path, reference_path;
  ReferenceFormat reference_format = ReferenceFormat::kAuto;  // the format actually read
  size_t num_model_images = 0, num_reference_cameras = 0;
  std::vector<std::string> unmatched_model, unmatched_reference;
  Sim3EstimationResult cameras;  // Sim(3) from the cameras, with per-camera errors
  bool has_icp = false;
  IcpResult icp;
  // Final reconstruction -> reference transform: the ICP rigid motion (if accepted) after cameras.transform.
  Sim3 transform;
  std::vector<std::string> written_files;
};

// Median / max / mean of a list of errors (all zero if empty).
struct ErrorStats {
  double median = 0, max = 0, mean = 0;
  size_t count = 0;
};
ErrorStats ComputeErrorStats(const std::vector<double>& values);

// Reads, matches, estimates, applies and writes (see the top of this file). Throws DataError for
// unreadable inputs or no common images, igev::Error for too few or degenerate cameras.
AlignResult AlignReconstruction(const AlignOptions& options);

// Estimation only, on an in-memory model and reference (no files touched).
AlignResult AlignModelToReference(const io::SparseModel& model, const std::vector<ReferenceCamera>& reference,
                                  const std::string& reference_source, const Sim3EstimationOptions& options = {});

// The report: transform (scale, rotation matrix, angle-axis, translation, 4x4), the centre error
// (reference units and relative to the scene size) and angular error per camera, their median and
// max over all and over inlier cameras, outliers, unmatched names and the ICP result.
std::string AlignmentReportJson(const AlignResult& result);
std::string AlignmentReportMarkdown(const AlignResult& result);

}  // namespace igev::align
