// Pictures of a point cloud without a display: a z-buffered splat renderer on the CPU.
//
// Written by hand because no dependency here renders headless: Open3D's Debian build has neither
// its filament offscreen renderer nor EGL, and its legacy Visualizer needs an X display; PCL's
// visualiser needs VTK with a window. A preview only has to show coverage, holes and colour
// bleeding, which a splat renderer seen from the input cameras does well.
//
// Each point is projected with a pinhole camera and drawn as a (2r+1)^2 square where it is nearer
// than what the z-buffer holds; colours are the cloud's RGB, optionally shaded by the normals
// (headlight: brightness 1 - shading + shading * |n . ray|) so that flat regions show their shape.
#pragma once

#include <Eigen/Core>

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "io/point_cloud.h"

namespace igev::fusion {

struct FusionView;

struct CloudRenderOptions {
  // Longer side of each rendered view in pixels (the camera's K is scaled to it).
  int max_size = 800;
  // Splat half-size in pixels; < 0 picks it from the point density (1 for dense clouds, up to 3).
  int point_radius = -1;
  // 0 = flat colours; 1 = brightness from the normal alone. Ignored without normals.
  double shading = 0.35;
  std::array<uint8_t, 3> background = {255, 255, 255};  // RGB
  // Views tiled side by side by RenderCloudFromViews (spread over the list of cameras).
  int num_views = 3;
  void Check() const;
};

// Renders `cloud` as seen by a camera (world_to_cam, K for a width x height image) into an
// image of that size (CV_8UC3, RGB order). Points behind the camera or outside it are skipped.
cv::Mat RenderPointCloud(const io::PointCloud& cloud, const Eigen::Matrix3d& K, const Eigen::Matrix4d& world_to_cam,
                         int width, int height, const CloudRenderOptions& options);

// Renders the cloud from options.num_views of the views' cameras (first, then evenly spread) at
// most options.max_size pixels on the longer side, tiled horizontally. Views whose image size is
// unknown (camera_width 0 and an unreadable image) are skipped; throws igev::Error if none is left.
cv::Mat RenderCloudFromViews(const io::PointCloud& cloud, const std::vector<FusionView>& views,
                             const CloudRenderOptions& options);

// RenderCloudFromViews written as a PNG (atomically).
void WriteCloudPreview(const std::string& path, const io::PointCloud& cloud, const std::vector<FusionView>& views,
                       const CloudRenderOptions& options = CloudRenderOptions());

}  // namespace igev::fusion
