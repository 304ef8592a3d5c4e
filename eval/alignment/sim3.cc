#include "eval/alignment/sim3.h"

#include <ceres/ceres.h>
#include <ceres/rotation.h>

#include <Eigen/Geometry>
#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <memory>

#include "io/base/check.h"
#include "io/base/logging.h"

namespace igev::align {
namespace {

double Median(std::vector<double> values) {
  if (values.empty()) return 0;
  const size_t mid = values.size() / 2;
  std::nth_element(values.begin(), values.begin() + mid, values.end());
  double m = values[mid];
  if (values.size() % 2 == 0) {
    m = 0.5 * (m + *std::max_element(values.begin(), values.begin() + mid));
  }
  return m;
}

Eigen::Matrix3Xd ToMatrix(const std::vector<Eigen::Vector3d>& points) {
  Eigen::Matrix3Xd m(3, points.size());
  for (size_t i = 0; i < points.size(); ++i) m.col(i) = points[i];
  return m;
}

// residual = (s R c_rec + t - c_ref) / scene_size; parameters: log s, angle-axis, t.
struct CenterResidual {
  CenterResidual(const Eigen::Vector3d& rec, const Eigen::Vector3d& ref, double inv_scene_size)
      : rec_(rec), ref_(ref), inv_scene_size_(inv_scene_size) {}

  template <typename T>
  bool operator()(const T* log_scale, const T* angle_axis, const T* translation, T* residual) const {
    const T rec[3] = {T(rec_.x()), T(rec_.y()), T(rec_.z())};
    T rotated[3];
    ceres::AngleAxisRotatePoint(angle_axis, rec, rotated);
    const T scale = ceres::exp(log_scale[0]);
    for (int k = 0; k < 3; ++k) {
      residual[k] = (scale * rotated[k] + translation[k] - T(ref_[k])) * T(inv_scene_size_);
    }
    return true;
  }

  Eigen::Vector3d rec_, ref_;
  double inv_scene_size_;
};

// residual = weight * angle-axis(R_ref * R * R_rec^T): zero when the aligned camera rotation
// R_rec * R^T equals the reference one.
struct RotationResidual {
  RotationResidual(const Eigen::Matrix3d& rec, const Eigen::Matrix3d& ref, double weight)
      : rec_t_(rec.transpose()), ref_(ref), weight_(weight) {}

  template <typename T>
  bool operator()(const T* angle_axis, T* residual) const {
    Eigen::Matrix<T, 3, 3> rotation;  // column-major, as Ceres' default adapter expects
    ceres::AngleAxisToRotationMatrix(angle_axis, rotation.data());
    const Eigen::Matrix<T, 3, 3> error = ref_.cast<T>() * rotation * rec_t_.cast<T>();
    T error_aa[3];
    ceres::RotationMatrixToAngleAxis(error.data(), error_aa);
    for (int k = 0; k < 3; ++k) residual[k] = T(weight_) * error_aa[k];
    return true;
  }

  Eigen::Matrix3d rec_t_, ref_;
  double weight_;
};

ceres::LossFunction* MakeLoss(RobustLoss loss, double scale) {
  switch (loss) {
    case RobustLoss::kNone:
      return nullptr;
    case RobustLoss::kHuber:
      return new ceres::HuberLoss(scale);
    case RobustLoss::kCauchy:
      return new ceres::CauchyLoss(scale);
  }
  return nullptr;
}

std::vector<bool> FlagOutliers(const std::vector<CameraAlignmentError>& errors, double scene_size,
                               const Sim3EstimationOptions& options) {
  std::vector<double> centers, angles;
  for (const auto& e : errors) {
    centers.push_back(e.center_error);
    angles.push_back(e.angular_error_deg);
  }
  const double center_threshold =
      std::max(options.outlier_factor * Median(centers), options.outlier_min_error * scene_size);
  const double angle_threshold = std::max(options.outlier_factor * Median(angles), options.outlier_min_angle_deg);
  std::vector<bool> outlier(errors.size());
  for (size_t i = 0; i < errors.size(); ++i) {
    outlier[i] = errors[i].center_error > center_threshold || errors[i].angular_error_deg > angle_threshold;
  }
  return outlier;
}

}  // namespace

Eigen::Matrix4d Sim3::Matrix() const {
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m.topLeftCorner<3, 3>() = scale * rotation;
  m.topRightCorner<3, 1>() = translation;
  return m;
}

Sim3 Sim3::FromMatrix(const Eigen::Matrix4d& matrix) {
  const Eigen::Matrix3d sr = matrix.topLeftCorner<3, 3>();
  const double det = sr.determinant();
  THROW_CHECK(std::isfinite(det) && det > 0) << "the 3x3 block of a Sim(3) matrix must have a positive determinant";
  Sim3 sim;
  sim.scale = std::cbrt(det);
  sim.rotation = sr / sim.scale;
  THROW_CHECK((sim.rotation.transpose() * sim.rotation - Eigen::Matrix3d::Identity()).norm() < 1e-6)
      << "the 3x3 block of a Sim(3) matrix is not a scaled rotation";
  sim.translation = matrix.topRightCorner<3, 1>();
  return sim;
}

Sim3 Sim3::Inverse() const {
  Sim3 inv;
  inv.scale = 1.0 / scale;
  inv.rotation = rotation.transpose();
  inv.translation = -inv.scale * (inv.rotation * translation);
  return inv;
}

Sim3 Sim3::operator*(const Sim3& other) const {
  Sim3 out;
  out.scale = scale * other.scale;
  out.rotation = rotation * other.rotation;
  out.translation = scale * (rotation * other.translation) + translation;
  return out;
}

RobustLoss RobustLossFromName(const std::string& name) {
  if (name == "none") return RobustLoss::kNone;
  if (name == "huber") return RobustLoss::kHuber;
  if (name == "cauchy") return RobustLoss::kCauchy;
  THROW_CHECK(false) << "unknown robust loss '" << name << "' (expected none, huber or cauchy)";
  return RobustLoss::kNone;
}

std::string RobustLossName(RobustLoss loss) {
  switch (loss) {
    case RobustLoss::kNone:
      return "none";
    case RobustLoss::kHuber:
      return "huber";
    case RobustLoss::kCauchy:
      return "cauchy";
  }
  return "?";
}

bool Sim3EstimationOptions::Check() const {
  THROW_CHECK_GT(center_loss_scale, 0);
  THROW_CHECK_GE(rotation_weight, 0);
  THROW_CHECK_GT(rotation_loss_scale, 0);
  THROW_CHECK_GT(outlier_factor, 1);
  THROW_CHECK_GE(outlier_min_error, 0);
  THROW_CHECK_GE(outlier_min_angle_deg, 0);
  THROW_CHECK(min_noncollinearity >= 0 && min_noncollinearity < 1) << min_noncollinearity;
  THROW_CHECK_GE(max_num_iterations, 0);
  return true;
}

double SceneSize(const std::vector<Eigen::Vector3d>& points) {
  if (points.empty()) return 0;
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  for (const auto& p : points) centroid += p;
  centroid /= static_cast<double>(points.size());
  std::vector<double> distances;
  distances.reserve(points.size());
  for (const auto& p : points) distances.push_back((p - centroid).norm());
  return Median(distances);
}

double NonCollinearity(const std::vector<Eigen::Vector3d>& points) {
  THROW_CHECK(!points.empty());
  Eigen::Matrix3Xd m = ToMatrix(points);
  m.colwise() -= m.rowwise().mean();
  const Eigen::Vector3d sv = Eigen::JacobiSVD<Eigen::Matrix3Xd>(m).singularValues();
  if (!(sv[0] > 0)) return 0;
  return sv[1] / sv[0];
}

Sim3 EstimateSim3Umeyama(const std::vector<Eigen::Vector3d>& src, const std::vector<Eigen::Vector3d>& dst,
                         double min_noncollinearity) {
  THROW_CHECK_EQ(src.size(), dst.size());
  THROW_CHECK_GE(src.size(), 3u) << "a similarity needs at least 3 corresponding camera centres";
  const double src_nc = NonCollinearity(src);
  const double dst_nc = NonCollinearity(dst);
  THROW_CHECK(src_nc >= min_noncollinearity && dst_nc >= min_noncollinearity)
      << "degenerate camera centres: they are (nearly) collinear or coincident (singular-value ratio "
      << "reconstruction " << src_nc << ", reference " << dst_nc << ", need >= " << min_noncollinearity
      << "), so the rotation about their line and the scale are not determined";
  const Eigen::Matrix4d m = Eigen::umeyama(ToMatrix(src), ToMatrix(dst), /*with_scaling=*/true);
  return Sim3::FromMatrix(m);
}

double RotationAngleDeg(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b) {
  // Through the quaternion: accurate for small angles, unlike acos of the trace.
  const Eigen::Quaterniond q(a * b.transpose());
  return Eigen::AngleAxisd(q.normalized()).angle() * 180.0 / M_PI;
}

std::vector<CameraAlignmentError> ComputeAlignmentErrors(const std::vector<CameraCorrespondence>& correspondences,
                                                         const Sim3& transform) {
  std::vector<CameraAlignmentError> errors;
  errors.reserve(correspondences.size());
  for (const auto& c : correspondences) {
    CameraAlignmentError e;
    e.name = c.name;
    e.center_error = (transform.Apply(c.center_rec) - c.center_ref).norm();
    e.angular_error_deg = RotationAngleDeg(c.rotation_ref, transform.ApplyToCameraRotation(c.rotation_rec));
    errors.push_back(e);
  }
  return errors;
}

Sim3EstimationResult EstimateSim3(const std::vector<CameraCorrespondence>& correspondences,
                                  const Sim3EstimationOptions& options) {
  THROW_CHECK(options.Check());
  THROW_CHECK_GE(correspondences.size(), 3u)
      << "need at least 3 cameras common to the reconstruction and the reference, got " << correspondences.size();
  std::vector<Eigen::Vector3d> rec, ref;
  for (const auto& c : correspondences) {
    THROW_CHECK(c.center_rec.allFinite() && c.center_ref.allFinite()) << "non-finite camera centre for " << c.name;
    rec.push_back(c.center_rec);
    ref.push_back(c.center_ref);
  }

  Sim3EstimationResult result;
  result.scene_size = SceneSize(ref);
  THROW_CHECK_GT(result.scene_size, 0) << "reference camera centres coincide";
  result.initial_transform = EstimateSim3Umeyama(rec, ref, options.min_noncollinearity);

  // Trimmed re-estimation: gross outliers bias the all-camera Umeyama start, and a start far from
  // the inliers' optimum can trap the robust refinement.
  Sim3 start = result.initial_transform;
  for (int iteration = 0; iteration < 3; ++iteration) {
    const std::vector<bool> outlier = FlagOutliers(ComputeAlignmentErrors(correspondences, start),
                                                   result.scene_size, options);
    std::vector<Eigen::Vector3d> rec_in, ref_in;
    for (size_t i = 0; i < outlier.size(); ++i) {
      if (!outlier[i]) {
        rec_in.push_back(rec[i]);
        ref_in.push_back(ref[i]);
      }
    }
    if (rec_in.size() == rec.size() || rec_in.size() < 3 || NonCollinearity(rec_in) < options.min_noncollinearity ||
        NonCollinearity(ref_in) < options.min_noncollinearity) {
      break;
    }
    start = EstimateSim3Umeyama(rec_in, ref_in, options.min_noncollinearity);
  }

  Sim3 final_transform = start;
  if (options.max_num_iterations > 0) {
    double log_scale = std::log(start.scale);
    Eigen::Vector3d angle_axis;
    {
      const Eigen::AngleAxisd aa(start.rotation);
      angle_axis = aa.angle() * aa.axis();
    }
    Eigen::Vector3d translation = start.translation;

    ceres::Problem problem;
    const double inv_scene_size = 1.0 / result.scene_size;
    for (const auto& c : correspondences) {
      problem.AddResidualBlock(new ceres::AutoDiffCostFunction<CenterResidual, 3, 1, 3, 3>(
                                   new CenterResidual(c.center_rec, c.center_ref, inv_scene_size)),
                               MakeLoss(options.loss, options.center_loss_scale), &log_scale, angle_axis.data(),
                               translation.data());
      if (options.rotation_weight > 0) {
        problem.AddResidualBlock(new ceres::AutoDiffCostFunction<RotationResidual, 3, 3>(
                                     new RotationResidual(c.rotation_rec, c.rotation_ref, options.rotation_weight)),
                                 MakeLoss(options.loss, options.rotation_weight * options.rotation_loss_scale),
                                 angle_axis.data());
      }
    }
    ceres::Solver::Options solver_options;
    solver_options.linear_solver_type = ceres::DENSE_QR;
    solver_options.max_num_iterations = options.max_num_iterations;
    solver_options.function_tolerance = 1e-12;
    solver_options.gradient_tolerance = 1e-14;
    solver_options.parameter_tolerance = 1e-12;
    solver_options.num_threads = 1;
    solver_options.logging_type = ceres::SILENT;
    ceres::Solver::Summary summary;
    ceres::Solve(solver_options, &problem, &summary);
    result.solver_summary = summary.BriefReport();
    if (summary.IsSolutionUsable() && std::isfinite(log_scale) && angle_axis.allFinite() && translation.allFinite()) {
      final_transform.scale = std::exp(log_scale);
      const double angle = angle_axis.norm();
      final_transform.rotation = angle > 0 ? Eigen::AngleAxisd(angle, angle_axis / angle).toRotationMatrix()
                                           : Eigen::Matrix3d::Identity();
      final_transform.translation = translation;
      result.refined = true;
    } else {
      LOG_WARNING << "Sim(3) refinement failed, keeping the closed-form estimate: " << result.solver_summary;
    }
  }

  result.transform = final_transform;
  result.errors = ComputeAlignmentErrors(correspondences, final_transform);
  const std::vector<bool> outlier = FlagOutliers(result.errors, result.scene_size, options);
  for (size_t i = 0; i < outlier.size(); ++i) {
    result.errors[i].outlier = outlier[i];
    result.num_outliers += outlier[i] ? 1 : 0;
  }
  return result;
}

}  // namespace igev::align
