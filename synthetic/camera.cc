#include "synthetic/camera.h"

#include <cmath>

#include <Eigen/Geometry>
#include <Eigen/LU>

#include "io/base/check.h"

namespace igev::synthetic {

Eigen::Vector3d PinholeCamera::Project(const Eigen::Vector3d& world) const {
  const Eigen::Vector3d cam = R() * world + t();
  const Eigen::Vector3d pix = K * cam;
  return Eigen::Vector3d(pix.x() / pix.z(), pix.y() / pix.z(), cam.z());
}

Eigen::Vector3d PinholeCamera::Unproject(double col, double row, double depth) const {
  const Eigen::Vector3d cam = depth * (K.inverse() * Eigen::Vector3d(col, row, 1));
  return R().transpose() * (cam - t());
}

std::vector<double> PinholeCamera::ToColmapParams() const {
  return {K(0, 0), K(1, 1), K(0, 2) + 0.5, K(1, 2) + 0.5};
}

PinholeCamera PinholeCamera::Shifted(const Eigen::Vector3d& offset) const {
  PinholeCamera shifted = *this;
  // A camera centre moved by +offset (camera axes) sees points at cam - offset.
  shifted.cam_from_world.topRightCorner<3, 1>() = t() - offset;
  return shifted;
}

Eigen::Matrix3d IntrinsicsFromFov(int width, int height, double horizontal_fov_degrees) {
  THROW_CHECK(width > 0 && height > 0);
  THROW_CHECK(horizontal_fov_degrees > 1 && horizontal_fov_degrees < 179);
  const double f = 0.5 * width / std::tan(0.5 * horizontal_fov_degrees * M_PI / 180);
  Eigen::Matrix3d K = Eigen::Matrix3d::Identity();
  K(0, 0) = f;
  K(1, 1) = f;
  K(0, 2) = 0.5 * (width - 1);
  K(1, 2) = 0.5 * (height - 1);
  return K;
}

Eigen::Matrix4d LookAt(const Eigen::Vector3d& eye, const Eigen::Vector3d& target, const Eigen::Vector3d& up) {
  const Eigen::Vector3d z = (target - eye).normalized();
  Eigen::Vector3d x = z.cross(up);
  THROW_CHECK_GT(x.norm(), 1e-9) << "viewing direction parallel to the up vector";
  x.normalize();
  const Eigen::Vector3d y = z.cross(x);
  Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
  T.block<1, 3>(0, 0) = x.transpose();
  T.block<1, 3>(1, 0) = y.transpose();
  T.block<1, 3>(2, 0) = z.transpose();
  T.topRightCorner<3, 1>() = -T.topLeftCorner<3, 3>() * eye;
  return T;
}

bool RingRigOptions::Check() const {
  return num_views >= 1 && radius > 0 && min_elevation_deg <= max_elevation_deg && max_elevation_deg < 89 &&
         min_elevation_deg > -89 && num_rings >= 1 && azimuth_span_deg > 0 && azimuth_span_deg <= 360 &&
         position_jitter >= 0 && target_jitter >= 0 && roll_jitter_deg >= 0;
}

std::vector<PinholeCamera> MakeRingRig(const RingRigOptions& options, const Eigen::Vector3d& target, int width,
                                       int height, const Eigen::Matrix3d& K, Rng& rng) {
  THROW_CHECK(options.Check()) << "invalid RingRigOptions";
  const double start = rng.Uniform(0, 2 * M_PI);
  const double span = options.azimuth_span_deg * M_PI / 180;
  const bool closed = options.azimuth_span_deg >= 360;
  std::vector<PinholeCamera> cameras;
  for (int i = 0; i < options.num_views; ++i) {
    const int ring = i * options.num_rings / options.num_views;
    const int first = (ring * options.num_views + options.num_rings - 1) / options.num_rings;
    const int next = ((ring + 1) * options.num_views + options.num_rings - 1) / options.num_rings;
    const int in_ring = next - first;
    const int k = i - first;
    const double elevation_deg =
        options.num_rings == 1 ? 0.5 * (options.min_elevation_deg + options.max_elevation_deg)
                               : options.min_elevation_deg + (options.max_elevation_deg - options.min_elevation_deg) *
                                                                 ring / (options.num_rings - 1);
    // Rings are offset by half a step so views on neighbouring rings interleave.
    const double frac = closed ? (k + 0.5 * (ring % 2)) / in_ring
                               : (in_ring == 1 ? 0.5 : static_cast<double>(k) / (in_ring - 1));
    const double azimuth = start + span * frac;
    const double elevation = elevation_deg * M_PI / 180;
    Eigen::Vector3d eye = target + options.radius * Eigen::Vector3d(std::cos(elevation) * std::cos(azimuth),
                                                                    std::cos(elevation) * std::sin(azimuth),
                                                                    std::sin(elevation));
    Eigen::Vector3d look = target;
    eye += options.radius * options.position_jitter * Eigen::Vector3d(rng.Normal(), rng.Normal(), rng.Normal());
    look += options.radius * options.target_jitter * Eigen::Vector3d(rng.Normal(), rng.Normal(), rng.Normal());
    const double roll = options.roll_jitter_deg * M_PI / 180 * rng.Normal();
    Eigen::Matrix4d cam_from_world = LookAt(eye, look, Eigen::Vector3d::UnitZ());
    const Eigen::Matrix3d roll_m = Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    Eigen::Matrix4d roll4 = Eigen::Matrix4d::Identity();
    roll4.topLeftCorner<3, 3>() = roll_m;
    PinholeCamera camera;
    camera.width = width;
    camera.height = height;
    camera.K = K;
    camera.cam_from_world = roll4 * cam_from_world;
    cameras.push_back(camera);
  }
  return cameras;
}

bool LinearRigOptions::Check() const {
  return num_views >= 1 && distance > 0 && step_disparity > 0 && min_elevation_deg <= max_elevation_deg &&
         max_elevation_deg < 89 && min_elevation_deg > -89 && position_jitter >= 0 && rotation_jitter_deg >= 0;
}

std::vector<PinholeCamera> MakeLinearRig(const LinearRigOptions& options, const Eigen::Vector3d& target, int width,
                                         int height, const Eigen::Matrix3d& K, Rng& rng) {
  THROW_CHECK(options.Check()) << "invalid LinearRigOptions";
  const double azimuth = rng.Uniform(0, 2 * M_PI);
  const double elevation = rng.Uniform(options.min_elevation_deg, options.max_elevation_deg) * M_PI / 180;
  const Eigen::Vector3d middle =
      target + options.distance * Eigen::Vector3d(std::cos(elevation) * std::cos(azimuth),
                                                  std::cos(elevation) * std::sin(azimuth), std::sin(elevation));
  const Eigen::Matrix4d middle_from_world = LookAt(middle, target, Eigen::Vector3d::UnitZ());
  const Eigen::Matrix3d R = middle_from_world.topLeftCorner<3, 3>();
  const Eigen::Vector3d right = R.row(0).transpose();
  const double step = options.step_disparity * options.distance / K(0, 0);
  const double centre = 0.5 * (options.num_views - 1);
  std::vector<PinholeCamera> cameras;
  for (int i = 0; i < options.num_views; ++i) {
    Eigen::Vector3d eye = middle + (i - centre) * step * right;
    eye += step * options.position_jitter * Eigen::Vector3d(rng.Normal(), rng.Normal(), rng.Normal());
    Eigen::Matrix3d Ri = R;
    if (options.rotation_jitter_deg > 0) {
      const Eigen::Vector3d axis = Eigen::Vector3d(rng.Normal(), rng.Normal(), rng.Normal()).normalized();
      const double angle = options.rotation_jitter_deg * M_PI / 180 * rng.Normal();
      Ri = Eigen::AngleAxisd(angle, axis).toRotationMatrix() * R;
    }
    PinholeCamera camera;
    camera.width = width;
    camera.height = height;
    camera.K = K;
    camera.cam_from_world.topLeftCorner<3, 3>() = Ri;
    camera.cam_from_world.topRightCorner<3, 1>() = -Ri * eye;
    cameras.push_back(camera);
  }
  return cameras;
}

}  // namespace igev::synthetic
