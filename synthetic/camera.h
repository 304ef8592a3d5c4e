// Pinhole cameras for the synthetic renderer and the rigs the data sets use.
//
// Conventions (those of the MVSNet cam.txt files the sets are written in):
//   * cam_from_world is the 4x4 world-to-camera transform [R t; 0 0 0 1]; camera axes x right, y down,
//     z forward; the camera centre is -R^T t.
//   * K maps camera coordinates to pixels with pixel centres at INTEGER coordinates: pixel (col, row)
//     has its centre at (col, row), as in the MVSNet / IGEV code (align_corners-style scaling).
//     COLMAP puts the top-left pixel centre at (0.5, 0.5), so a COLMAP model of the same camera has
//     cx_colmap = K(0,2) + 0.5 and cy_colmap = K(1,2) + 0.5 (see ToColmapParams).
//   * Depth is the z coordinate in the camera frame (not the distance along the ray).
#pragma once

#include <Eigen/Core>
#include <vector>

#include "synthetic/random.h"

namespace igev::synthetic {

struct PinholeCamera {
  int width = 0;
  int height = 0;
  Eigen::Matrix3d K = Eigen::Matrix3d::Identity();
  Eigen::Matrix4d cam_from_world = Eigen::Matrix4d::Identity();

  Eigen::Matrix3d R() const { return cam_from_world.topLeftCorner<3, 3>(); }
  Eigen::Vector3d t() const { return cam_from_world.topRightCorner<3, 1>(); }
  Eigen::Vector3d Center() const { return -R().transpose() * t(); }
  // (col, row, depth) of a world point.
  Eigen::Vector3d Project(const Eigen::Vector3d& world) const;
  // World point at pixel (col, row) with z-depth `depth`.
  Eigen::Vector3d Unproject(double col, double row, double depth) const;
  // COLMAP PINHOLE parameters fx, fy, cx, cy (half-pixel shifted principal point).
  std::vector<double> ToColmapParams() const;
  // The same camera moved by `offset` along its own axes (camera frame), e.g. (b, 0, 0) for the right
  // camera of a rectified pair with baseline b.
  PinholeCamera Shifted(const Eigen::Vector3d& offset) const;
};

// K with the given horizontal field of view, square pixels and the principal point at the image centre
// ((width - 1) / 2, (height - 1) / 2 under the integer-centre convention).
Eigen::Matrix3d IntrinsicsFromFov(int width, int height, double horizontal_fov_degrees);

// World-to-camera transform of a camera at `eye` looking at `target`, with `up` pointing up in the image.
Eigen::Matrix4d LookAt(const Eigen::Vector3d& eye, const Eigen::Vector3d& target, const Eigen::Vector3d& up);

struct RingRigOptions {
  int num_views = 16;
  double radius = 3.0;               // distance from the target (scene units)
  double min_elevation_deg = 20;     // views alternate between rings from min to max elevation
  double max_elevation_deg = 45;
  int num_rings = 1;                 // 1: all views at the mean elevation
  double azimuth_span_deg = 360;     // arc covered (360 = full ring)
  double position_jitter = 0;        // relative random jitter of each camera position (x radius)
  double target_jitter = 0;          // random offset of each look-at point (x radius)
  double roll_jitter_deg = 0;        // random roll about the viewing axis

  bool Check() const;
};

// Cameras on one or more rings around `target` (z up), ordered by ring then azimuth. The start azimuth
// is drawn from `rng`, as are the jitters; with zero jitters the rig is exactly regular.
std::vector<PinholeCamera> MakeRingRig(const RingRigOptions& options, const Eigen::Vector3d& target, int width,
                                       int height, const Eigen::Matrix3d& K, Rng& rng);

// A multi-baseline array: cameras in a row along the middle camera's x axis, all with its orientation
// (a rectified set, as Middlebury's multi-view sequences), a fixed step between neighbours. The
// middle camera stands at `distance` from `target` at an elevation ~ U(min, max) and a random azimuth,
// looking at it. The step is chosen so that a point at the target's depth moves by `step_disparity`
// pixels between neighbouring views (step = step_disparity * distance / f). With the jitters at zero
// the set is exactly rectified (disparity per step = f * step / z); non-zero jitters make it a
// hand-held row of photographs.
struct LinearRigOptions {
  int num_views = 9;
  double distance = 3.0;
  double step_disparity = 8;         // pixels per step at the target's depth
  double min_elevation_deg = 5;
  double max_elevation_deg = 30;
  double position_jitter = 0;        // relative random jitter of each position (x step)
  double rotation_jitter_deg = 0;    // random rotation of each camera about random axes

  bool Check() const;
};

std::vector<PinholeCamera> MakeLinearRig(const LinearRigOptions& options, const Eigen::Vector3d& target, int width,
                                         int height, const Eigen::Matrix3d& K, Rng& rng);

}  // namespace igev::synthetic
