// Geometry from rendered ground truth: warping one view into another, MVSNet-style view pairs,
// disparities, depth ranges and point clouds.
#pragma once

#include <utility>
#include <vector>

#include <opencv2/core.hpp>

#include "io/mvsnet_io.h"
#include "io/point_cloud.h"
#include "synthetic/camera.h"
#include "synthetic/scene.h"

namespace igev::synthetic {

struct WarpResult {
  cv::Mat image;  // CV_32FC3 (or CV_32FC1): the source image resampled at the reference pixels
  cv::Mat valid;  // CV_8U, 255 where the reference pixel is seen, unoccluded, by the source view
};

// Back-projects every reference pixel with its depth, projects it into the source view and samples the
// source image bilinearly there. A pixel is valid when its depth is > 0, it lands inside the source
// image, and all four source pixels around it carry a depth within `max_relative_depth_error` of the
// projected depth (so neither occlusions nor depth edges are interpolated across).
WarpResult WarpWithDepth(const cv::Mat& source_image, const PinholeCamera& source, const cv::Mat& source_depth,
                         const PinholeCamera& reference, const cv::Mat& reference_depth,
                         double max_relative_depth_error = 0.01);

// MVSNet's view-selection score from dense ground truth: for every `stride`-th reference pixel with a
// depth, and every other view that sees that point unoccluded (1% depth test), add
// G(theta) = exp(-(theta - 5)^2 / (2 sigma^2)), sigma = 1 below 5 degrees and 10 above, where theta is
// the angle between the two viewing rays. Each view keeps its `max_sources` best-scoring sources.
std::vector<io::ViewPair> ComputeViewPairs(const std::vector<PinholeCamera>& cameras,
                                           const std::vector<cv::Mat>& depths, int max_sources = 10,
                                           int stride = 8);

// Disparity f * baseline / z (CV_32F) of a left depth map; +infinity where depth <= 0.
cv::Mat DisparityFromDepth(const cv::Mat& depth, double focal, double baseline);

// [min * (1 - margin), max * (1 + margin)] of the positive depths; throws if there are none.
std::pair<double, double> DepthRange(const cv::Mat& depth, double margin);

// World points (with colours from `rgb`, CV_8UC3, if not empty) of every `stride`-th pixel with depth > 0.
io::PointCloud BackprojectDepth(const PinholeCamera& camera, const cv::Mat& depth, const cv::Mat& rgb,
                                int stride = 1);

// Keeps one point per cubic voxel of side `voxel` (the first in input order), deterministically.
io::PointCloud VoxelDownsample(const io::PointCloud& cloud, double voxel);

// All objects' triangles in world coordinates, with vertex normals (the ground-truth surface).
io::TriangleMesh SceneToMesh(const Scene& scene);

}  // namespace igev::synthetic
