// Normals of fused points from the fused depth map of their reference view (no neighbour search over
// the whole cloud, so it costs O(pixels) per view and keeps memory bounded; Open3D's EstimateNormals
// on millions of points would need a global KD-tree). Oriented towards the reference camera, which
// is what Poisson meshing needs.
#pragma once

#include <Eigen/Core>
#include <vector>

#include <opencv2/core.hpp>

#include "fusion/consistency.h"

namespace igev::fusion {

// For every pixel with mask != 0 (row-major order), the world-frame unit normal of the surface seen
// there: the cross product of the central differences of the back-projected 4-neighbours that are
// also in the mask (one-sided where only one side is; a neighbour whose depth differs by more than
// max_depth_jump * depth is ignored). Without a usable neighbour along x or y, the normal is the unit
// vector from the point to the camera. depth: CV_64FC1, mask: CV_8UC1 of the same size.
std::vector<Eigen::Vector3d> EstimateDepthMapNormals(const cv::Mat& depth, const cv::Mat& mask,
                                                     const FusionCamera& camera, double max_depth_jump);

}  // namespace igev::fusion
