// Optional last step of the alignment: point-to-plane ICP (Open3D) of a fused cloud, already moved
// into the reference frame by the camera Sim(3), against ground-truth points. ICP refines a rigid
// motion only: the scale comes from the cameras, whose spread fixes it far better than a partial,
// noisy surface does. Open3D stays inside icp.cc.
#pragma once

#include <Eigen/Core>
#include <string>

#include "io/point_cloud.h"

namespace igev::align {

struct IcpOptions {
  // Largest source-target distance that counts as a correspondence, reference units;
  // 0 = 1% of the ground truth's bounding-box diagonal.
  double max_correspondence_distance = 0;
  // Voxel size of the downsampling of both clouds before ICP, reference units; 0 = none.
  double voxel_size = 0;
  // Radius for the ground-truth normals when the file has none, reference units;
  // 0 = 2 * max_correspondence_distance. Up to normal_max_neighbors points are used.
  double normal_radius = 0;
  int normal_max_neighbors = 30;
  // Open3D's ICPConvergenceCriteria.
  int max_iterations = 50;
  double relative_fitness = 1e-6;
  double relative_rmse = 1e-6;
  // The refinement is rejected (identity kept) if fewer than this fraction of the source points
  // find a correspondence after ICP.
  double min_fitness = 0.2;

  bool Check() const;
};

struct IcpResult {
  Eigen::Matrix4d rigid = Eigen::Matrix4d::Identity();  // reference frame -> reference frame
  bool accepted = false;              // false: fitness below min_fitness, rigid left at identity
  double max_correspondence_distance = 0;  // the distance actually used
  double initial_fitness = 0, initial_rmse = 0;  // before ICP (fraction matched, RMSE of matches)
  double fitness = 0, rmse = 0;                  // after ICP
  size_t num_source_points = 0, num_target_points = 0;  // after downsampling
};

// `source` is the reconstruction's cloud in the reference frame, `target` the ground truth.
// Throws igev::Error if either cloud is empty.
IcpResult RefineIcpPointToPlane(const io::PointCloud& source, const io::PointCloud& target,
                                const IcpOptions& options = {});

}  // namespace igev::align
