// Similarity transforms (Sim(3)) and their estimation from corresponding camera centres and
// orientations: a closed-form start (Umeyama 1991, Eigen::umeyama), then a robust refinement with
// Ceres (robust loss on centre residuals + a rotation term), with outlier cameras reported.
//
// Convention: a Sim3 maps reconstruction coordinates to reference coordinates,
//   x_ref = scale * R * x_rec + t.
// A camera with world-to-camera rotation R_cam (reconstruction frame) has, after the transform,
// the world-to-camera rotation R_cam * R^T, and its centre c maps to scale * R * c + t.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <string>
#include <vector>

namespace igev::align {

struct Sim3 {
  double scale = 1.0;
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();

  // 4x4 [sR t; 0 1].
  Eigen::Matrix4d Matrix() const;
  // From a 4x4 [sR t; 0 1]; throws igev::Error if the 3x3 block is not a positive multiple of a rotation.
  static Sim3 FromMatrix(const Eigen::Matrix4d& matrix);
  Eigen::Vector3d Apply(const Eigen::Vector3d& point) const { return scale * (rotation * point) + translation; }
  // World-to-camera rotation of a camera after the transform (R_cam * R^T).
  Eigen::Matrix3d ApplyToCameraRotation(const Eigen::Matrix3d& world_to_cam) const {
    return world_to_cam * rotation.transpose();
  }
  Sim3 Inverse() const;
  // (this * other)(x) = this(other(x)).
  Sim3 operator*(const Sim3& other) const;
};

// One correspondence: the same camera seen in both frames.
struct CameraCorrespondence {
  std::string name;                                     // reconstruction image name
  Eigen::Vector3d center_rec = Eigen::Vector3d::Zero();  // camera centre, reconstruction frame
  Eigen::Vector3d center_ref = Eigen::Vector3d::Zero();  // camera centre, reference frame
  Eigen::Matrix3d rotation_rec = Eigen::Matrix3d::Identity();  // world-to-camera, reconstruction
  Eigen::Matrix3d rotation_ref = Eigen::Matrix3d::Identity();  // world-to-camera, reference
};

enum class RobustLoss { kNone, kHuber, kCauchy };
// "none", "huber", "cauchy"; throws igev::Error for anything else.
RobustLoss RobustLossFromName(const std::string& name);
std::string RobustLossName(RobustLoss loss);

struct Sim3EstimationOptions {
  // Robust loss applied to each camera's centre and rotation residuals.
  RobustLoss loss = RobustLoss::kCauchy;
  // Scale of the robust loss for centre residuals, as a fraction of the scene size (see SceneSize):
  // residuals well above this count as outliers. 0.02 = 2% of the scene radius.
  double center_loss_scale = 0.02;
  // Weight of the rotation term: a rotation error of 1 radian costs as much as a centre error of
  // `rotation_weight` scene sizes. 0 disables the rotation term (centres only).
  double rotation_weight = 0.1;
  // Scale of the robust loss on the rotation residual, radians (0.05 rad ~ 2.9 deg).
  double rotation_loss_scale = 0.05;
  // A camera is an outlier if its centre error after alignment exceeds
  // max(outlier_factor * median centre error, outlier_min_error * scene size); the floor keeps
  // near-perfect data (median ~ 0) from flagging every camera.
  double outlier_factor = 5.0;
  double outlier_min_error = 1e-3;
  // Same rule for the angular error, with its own floor in degrees.
  double outlier_min_angle_deg = 0.5;
  // Fail (DataError-like igev::Error) if the smaller of the second/first singular values of the
  // centred camera centres falls below this: collinear or coincident centres do not fix a Sim(3).
  double min_noncollinearity = 1e-3;
  // Ceres iteration limit for the refinement; 0 skips the refinement (Umeyama only).
  int max_num_iterations = 100;

  bool Check() const;
};

struct CameraAlignmentError {
  std::string name;
  double center_error = 0;     // |T(c_rec) - c_ref|, reference units
  double angular_error_deg = 0;  // angle of R_ref * (R_rec R^T)^T, degrees
  bool outlier = false;
};

struct Sim3EstimationResult {
  Sim3 transform;          // reconstruction -> reference
  Sim3 initial_transform;  // the closed-form (Umeyama) start
  double scene_size = 0;   // median distance of reference centres from their centroid
  std::vector<CameraAlignmentError> errors;  // one per correspondence, same order
  int num_outliers = 0;
  bool refined = false;             // whether the Ceres refinement ran and converged/usable
  std::string solver_summary;       // Ceres BriefReport (empty if not refined)
};

// Median distance of the points from their centroid (the ring radius for a ring of cameras).
double SceneSize(const std::vector<Eigen::Vector3d>& points);

// Smallest singular value ratio sigma2 / sigma1 of the centred points (0 for collinear or
// coincident points, ~1 for well-spread ones). Needs at least one point.
double NonCollinearity(const std::vector<Eigen::Vector3d>& points);

// Closed-form least-squares Sim(3) with dst ~ T(src) (Umeyama). Throws igev::Error for fewer than
// 3 points, different sizes or (nearly) collinear points.
Sim3 EstimateSim3Umeyama(const std::vector<Eigen::Vector3d>& src, const std::vector<Eigen::Vector3d>& dst,
                         double min_noncollinearity = 1e-3);

// Errors of every correspondence under `transform`, without outlier flags.
std::vector<CameraAlignmentError> ComputeAlignmentErrors(const std::vector<CameraCorrespondence>& correspondences,
                                                         const Sim3& transform);

// Umeyama on all centres, a trimmed Umeyama on the cameras within outlier_factor * median, Ceres
// robust refinement over (log scale, angle-axis, translation), then outlier flagging.
// Throws igev::Error for fewer than 3 correspondences or degenerate centres.
Sim3EstimationResult EstimateSim3(const std::vector<CameraCorrespondence>& correspondences,
                                  const Sim3EstimationOptions& options = {});

// Angle between two rotations, degrees.
double RotationAngleDeg(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b);

}  // namespace igev::align
