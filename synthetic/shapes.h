// Triangle meshes of the primitive shapes the synthetic scenes are built from, in a local frame.
//
// Triangles are counter-clockwise seen from outside (normals point out). Vertices are duplicated
// along creases (box edges, cylinder rims) so that per-vertex normals give flat faces there and smooth
// shading elsewhere. Tessellation is fine enough that the mesh is within a stated chord error of the
// ideal surface; the renderer's depth is exact for the mesh, not for the ideal surface.
#pragma once

#include <Eigen/Core>
#include <vector>

#include "synthetic/random.h"

namespace igev::synthetic {

struct MeshData {
  std::vector<Eigen::Vector3f> vertices;   // local frame
  std::vector<Eigen::Vector3f> normals;    // unit shading normal per vertex
  std::vector<Eigen::Vector3i> triangles;  // vertex indices, counter-clockwise from outside

  size_t num_triangles() const { return triangles.size(); }
};

// Axis-aligned box centred at the origin with side lengths `size`.
MeshData MakeBox(const Eigen::Vector3f& size);
// UV sphere: `segments` around the z axis and segments/2 rings; chord error r (1 - cos(pi / segments)).
MeshData MakeSphere(float radius, int segments);
// Capped cylinder along z, centred at the origin.
MeshData MakeCylinder(float radius, float height, int segments);
// Torus around the z axis: tube centre circle of radius `major`, tube radius `minor`.
MeshData MakeTorus(float major, float minor, int major_segments, int minor_segments);
// A random smooth star-shaped blob: a subdivided icosahedron whose radius along each direction is
// radius * (1 + sum of random low-frequency waves), with amplitude up to `roughness` (0..0.6).
MeshData MakeBlob(float radius, float roughness, int subdivisions, Rng& rng);
// Rectangle in the z = 0 plane, centred, normal +z (one-sided; the renderer shades either side).
MeshData MakePlane(float width, float height);
// Inside of an axis-aligned box (normals pointing inwards): a room that encloses a camera.
MeshData MakeRoom(const Eigen::Vector3f& size);

// Area-weighted vertex normals from the triangles (replaces `normals`).
void ComputeVertexNormals(MeshData* mesh);

}  // namespace igev::synthetic
