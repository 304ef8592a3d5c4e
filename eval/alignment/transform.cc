#include "eval/alignment/transform.h"

#include <Eigen/Geometry>

#include "io/base/check.h"

namespace igev::align {

void TransformSparseModel(const Sim3& transform, io::SparseModel* model) {
  THROW_CHECK(model != nullptr);
  for (auto& [id, image] : model->images) {
    const Eigen::Matrix3d R = image.R() * transform.rotation.transpose();
    const Eigen::Vector3d t = transform.scale * image.tvec - R * transform.translation;
    Eigen::Quaterniond q(R);
    q.normalize();
    // COLMAP keeps qw >= 0; q and -q are the same rotation.
    if (q.w() < 0) q.coeffs() *= -1;
    image.qvec = Eigen::Vector4d(q.w(), q.x(), q.y(), q.z());
    image.tvec = t;
  }
  for (auto& [id, point] : model->points3D) point.xyz = transform.Apply(point.xyz);
}

namespace {
void TransformPointsAndNormals(const Sim3& transform, std::vector<Eigen::Vector3f>* points,
                               std::vector<Eigen::Vector3f>* normals) {
  const Eigen::Matrix3d sr = transform.scale * transform.rotation;
  for (auto& p : *points) p = (sr * p.cast<double>() + transform.translation).cast<float>();
  for (auto& n : *normals) n = (transform.rotation * n.cast<double>()).cast<float>();
}
}  // namespace

void TransformPointCloud(const Sim3& transform, io::PointCloud* cloud) {
  THROW_CHECK(cloud != nullptr);
  TransformPointsAndNormals(transform, &cloud->points, &cloud->normals);
}

void TransformTriangleMesh(const Sim3& transform, io::TriangleMesh* mesh) {
  THROW_CHECK(mesh != nullptr);
  TransformPointsAndNormals(transform, &mesh->vertices, &mesh->vertex_normals);
}

}  // namespace igev::align
