#include "eval/alignment/icp.h"

#include <open3d/geometry/KDTreeSearchParam.h>
#include <open3d/geometry/PointCloud.h>
#include <open3d/pipelines/registration/Registration.h>
#include <open3d/pipelines/registration/TransformationEstimation.h>

#include <memory>

#include "io/base/check.h"
#include "io/base/logging.h"

namespace igev::align {
namespace {

std::shared_ptr<open3d::geometry::PointCloud> ToOpen3d(const io::PointCloud& cloud) {
  auto out = std::make_shared<open3d::geometry::PointCloud>();
  out->points_.reserve(cloud.size());
  for (const auto& p : cloud.points) out->points_.push_back(p.cast<double>());
  if (cloud.HasNormals()) {
    out->normals_.reserve(cloud.size());
    for (const auto& n : cloud.normals) out->normals_.push_back(n.cast<double>());
  }
  return out;
}

}  // namespace

bool IcpOptions::Check() const {
  THROW_CHECK_GE(max_correspondence_distance, 0);
  THROW_CHECK_GE(voxel_size, 0);
  THROW_CHECK_GE(normal_radius, 0);
  THROW_CHECK_GE(normal_max_neighbors, 3);
  THROW_CHECK_GT(max_iterations, 0);
  THROW_CHECK_GT(relative_fitness, 0);
  THROW_CHECK_GT(relative_rmse, 0);
  THROW_CHECK(min_fitness >= 0 && min_fitness <= 1) << min_fitness;
  return true;
}

IcpResult RefineIcpPointToPlane(const io::PointCloud& source, const io::PointCloud& target,
                                const IcpOptions& options) {
  THROW_CHECK(options.Check());
  THROW_CHECK_GT(source.size(), 0u) << "ICP: the reconstruction's cloud is empty";
  THROW_CHECK_GT(target.size(), 0u) << "ICP: the ground-truth cloud is empty";
  namespace reg = open3d::pipelines::registration;

  auto src = ToOpen3d(source);
  auto dst = ToOpen3d(target);
  if (options.voxel_size > 0) {
    src = src->VoxelDownSample(options.voxel_size);
    dst = dst->VoxelDownSample(options.voxel_size);
  }
  IcpResult result;
  result.num_source_points = src->points_.size();
  result.num_target_points = dst->points_.size();
  result.max_correspondence_distance = options.max_correspondence_distance;
  if (result.max_correspondence_distance <= 0) {
    const double diagonal = (dst->GetMaxBound() - dst->GetMinBound()).norm();
    result.max_correspondence_distance = 0.01 * diagonal;
  }
  THROW_CHECK_GT(result.max_correspondence_distance, 0) << "ICP: the ground-truth points coincide";
  if (!dst->HasNormals()) {
    const double radius = options.normal_radius > 0 ? options.normal_radius : 2 * result.max_correspondence_distance;
    dst->EstimateNormals(open3d::geometry::KDTreeSearchParamHybrid(radius, options.normal_max_neighbors));
  }

  const Eigen::Matrix4d identity = Eigen::Matrix4d::Identity();
  const reg::RegistrationResult before =
      reg::EvaluateRegistration(*src, *dst, result.max_correspondence_distance, identity);
  result.initial_fitness = before.fitness_;
  result.initial_rmse = before.inlier_rmse_;
  const reg::RegistrationResult after = reg::RegistrationICP(
      *src, *dst, result.max_correspondence_distance, identity, reg::TransformationEstimationPointToPlane(),
      reg::ICPConvergenceCriteria(options.relative_fitness, options.relative_rmse, options.max_iterations));
  result.fitness = after.fitness_;
  result.rmse = after.inlier_rmse_;
  if (after.fitness_ >= options.min_fitness && after.transformation_.allFinite()) {
    result.rigid = after.transformation_;
    result.accepted = true;
  } else {
    LOG_WARNING << "ICP rejected: fitness " << after.fitness_ << " < " << options.min_fitness
                << " (max correspondence distance " << result.max_correspondence_distance << ")";
  }
  LOG_INFO << "ICP point-to-plane: fitness " << result.initial_fitness << " -> " << result.fitness << ", RMSE "
           << result.initial_rmse << " -> " << result.rmse;
  return result;
}

}  // namespace igev::align
