// Applying a Sim(3) (reconstruction -> reference, see sim3.h) to a sparse model, a point cloud and a
// triangle mesh. Camera poses follow the points: R' = R R_s^T, t' = s t - R' t_s, so every
// projection is unchanged (depths scale by s).
#pragma once

#include "eval/alignment/sim3.h"
#include "io/colmap_model.h"
#include "io/point_cloud.h"

namespace igev::align {

// Transforms image poses and 3-D points in place; cameras (intrinsics) are unchanged.
void TransformSparseModel(const Sim3& transform, io::SparseModel* model);
// Transforms points and rotates normals in place; colours are unchanged.
void TransformPointCloud(const Sim3& transform, io::PointCloud* cloud);
// Transforms vertices and rotates vertex normals in place; triangles are unchanged.
void TransformTriangleMesh(const Sim3& transform, io::TriangleMesh* mesh);

}  // namespace igev::align
