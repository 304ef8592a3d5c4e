#include "synthetic/shapes.h"

#include <Eigen/Geometry>

#include <array>
#include <cmath>
#include <map>
#include <utility>

#include "io/base/check.h"

namespace igev::synthetic {
namespace {

constexpr float kPi = static_cast<float>(M_PI);

void AddQuadFace(MeshData* mesh, const Eigen::Vector3f& n, const Eigen::Vector3f& u, const Eigen::Vector3f& v) {
  const int base = static_cast<int>(mesh->vertices.size());
  const std::array<Eigen::Vector3f, 4> corners = {-u - v, u - v, u + v, -u + v};
  for (const Eigen::Vector3f& c : corners) {
    mesh->vertices.push_back(n + c);
    mesh->normals.push_back(n.normalized());
  }
  mesh->triangles.emplace_back(base, base + 1, base + 2);
  mesh->triangles.emplace_back(base, base + 2, base + 3);
}

}  // namespace

MeshData MakeBox(const Eigen::Vector3f& size) {
  THROW_CHECK((size.array() > 0).all());
  const Eigen::Vector3f h = 0.5f * size;
  const Eigen::Vector3f ex = Eigen::Vector3f::UnitX(), ey = Eigen::Vector3f::UnitY(), ez = Eigen::Vector3f::UnitZ();
  MeshData mesh;
  // For each face u x v = n, so the quad's corner order is counter-clockwise seen from outside.
  AddQuadFace(&mesh, ex * h.x(), ey * h.y(), ez * h.z());
  AddQuadFace(&mesh, -ex * h.x(), ez * h.z(), ey * h.y());
  AddQuadFace(&mesh, ey * h.y(), ez * h.z(), ex * h.x());
  AddQuadFace(&mesh, -ey * h.y(), ex * h.x(), ez * h.z());
  AddQuadFace(&mesh, ez * h.z(), ex * h.x(), ey * h.y());
  AddQuadFace(&mesh, -ez * h.z(), ey * h.y(), ex * h.x());
  return mesh;
}

MeshData MakeSphere(float radius, int segments) {
  THROW_CHECK_GT(radius, 0.0f);
  THROW_CHECK_GE(segments, 6);
  const int rings = segments / 2;
  MeshData mesh;
  for (int i = 0; i <= rings; ++i) {
    const float theta = kPi * i / rings;
    for (int j = 0; j <= segments; ++j) {
      const float phi = 2 * kPi * j / segments;
      const Eigen::Vector3f n(std::sin(theta) * std::cos(phi), std::sin(theta) * std::sin(phi), std::cos(theta));
      mesh.vertices.push_back(radius * n);
      mesh.normals.push_back(n);
    }
  }
  for (int i = 0; i < rings; ++i) {
    for (int j = 0; j < segments; ++j) {
      const int a = i * (segments + 1) + j, b = a + 1, c = a + segments + 1, d = c + 1;
      if (i > 0) mesh.triangles.emplace_back(a, c, b);  // the others are degenerate at the poles
      if (i < rings - 1) mesh.triangles.emplace_back(b, c, d);
    }
  }
  return mesh;
}

MeshData MakeCylinder(float radius, float height, int segments) {
  THROW_CHECK(radius > 0 && height > 0);
  THROW_CHECK_GE(segments, 6);
  MeshData mesh;
  const float h = 0.5f * height;
  for (int j = 0; j <= segments; ++j) {
    const float phi = 2 * kPi * j / segments;
    const Eigen::Vector3f n(std::cos(phi), std::sin(phi), 0);
    mesh.vertices.push_back(radius * n - h * Eigen::Vector3f::UnitZ());
    mesh.vertices.push_back(radius * n + h * Eigen::Vector3f::UnitZ());
    mesh.normals.push_back(n);
    mesh.normals.push_back(n);
  }
  for (int j = 0; j < segments; ++j) {
    const int a = 2 * j, c = a + 1, b = a + 2, d = a + 3;
    mesh.triangles.emplace_back(a, b, c);
    mesh.triangles.emplace_back(b, d, c);
  }
  for (const float side : {1.0f, -1.0f}) {
    const int centre = static_cast<int>(mesh.vertices.size());
    const Eigen::Vector3f n = side * Eigen::Vector3f::UnitZ();
    mesh.vertices.push_back(h * n);
    mesh.normals.push_back(n);
    for (int j = 0; j <= segments; ++j) {
      const float phi = 2 * kPi * j / segments;
      mesh.vertices.push_back(Eigen::Vector3f(radius * std::cos(phi), radius * std::sin(phi), side * h));
      mesh.normals.push_back(n);
    }
    for (int j = 0; j < segments; ++j) {
      if (side > 0) {
        mesh.triangles.emplace_back(centre, centre + 1 + j, centre + 2 + j);
      } else {
        mesh.triangles.emplace_back(centre, centre + 2 + j, centre + 1 + j);
      }
    }
  }
  return mesh;
}

MeshData MakeTorus(float major, float minor, int major_segments, int minor_segments) {
  THROW_CHECK(major > minor && minor > 0);
  THROW_CHECK(major_segments >= 6 && minor_segments >= 4);
  MeshData mesh;
  for (int i = 0; i <= major_segments; ++i) {
    const float theta = 2 * kPi * i / major_segments;
    for (int j = 0; j <= minor_segments; ++j) {
      const float phi = 2 * kPi * j / minor_segments;
      const Eigen::Vector3f n(std::cos(phi) * std::cos(theta), std::cos(phi) * std::sin(theta), std::sin(phi));
      const Eigen::Vector3f centre(major * std::cos(theta), major * std::sin(theta), 0);
      mesh.vertices.push_back(centre + minor * n);
      mesh.normals.push_back(n);
    }
  }
  for (int i = 0; i < major_segments; ++i) {
    for (int j = 0; j < minor_segments; ++j) {
      const int a = i * (minor_segments + 1) + j, b = a + minor_segments + 1, c = a + 1, d = b + 1;
      mesh.triangles.emplace_back(a, b, c);
      mesh.triangles.emplace_back(b, d, c);
    }
  }
  return mesh;
}

MeshData MakeBlob(float radius, float roughness, int subdivisions, Rng& rng) {
  THROW_CHECK_GT(radius, 0.0f);
  THROW_CHECK(roughness >= 0 && roughness <= 0.6f);
  THROW_CHECK(subdivisions >= 0 && subdivisions <= 6);
  const float t = (1 + std::sqrt(5.0f)) / 2;
  std::vector<Eigen::Vector3f> v = {{-1, t, 0}, {1, t, 0}, {-1, -t, 0}, {1, -t, 0}, {0, -1, t}, {0, 1, t},
                                    {0, -1, -t}, {0, 1, -t}, {t, 0, -1}, {t, 0, 1}, {-t, 0, -1}, {-t, 0, 1}};
  for (auto& p : v) p.normalize();
  std::vector<Eigen::Vector3i> f = {{0, 11, 5}, {0, 5, 1},  {0, 1, 7},   {0, 7, 10}, {0, 10, 11},
                                    {1, 5, 9},  {5, 11, 4}, {11, 10, 2}, {10, 7, 6}, {7, 1, 8},
                                    {3, 9, 4},  {3, 4, 2},  {3, 2, 6},   {3, 6, 8},  {3, 8, 9},
                                    {4, 9, 5},  {2, 4, 11}, {6, 2, 10},  {8, 6, 7},  {9, 8, 1}};
  for (int s = 0; s < subdivisions; ++s) {
    std::map<std::pair<int, int>, int> midpoints;
    auto midpoint = [&](int a, int b) {
      const auto key = std::minmax(a, b);
      auto it = midpoints.find(key);
      if (it != midpoints.end()) return it->second;
      v.push_back((v[a] + v[b]).normalized());
      return midpoints[key] = static_cast<int>(v.size()) - 1;
    };
    std::vector<Eigen::Vector3i> next;
    for (const auto& tri : f) {
      const int ab = midpoint(tri[0], tri[1]), bc = midpoint(tri[1], tri[2]), ca = midpoint(tri[2], tri[0]);
      next.emplace_back(tri[0], ab, ca);
      next.emplace_back(tri[1], bc, ab);
      next.emplace_back(tri[2], ca, bc);
      next.emplace_back(ab, bc, ca);
    }
    f.swap(next);
  }
  // Orient every triangle outwards (the blob is star-shaped around the origin).
  for (auto& tri : f) {
    const Eigen::Vector3f n = (v[tri[1]] - v[tri[0]]).cross(v[tri[2]] - v[tri[0]]);
    if (n.dot(v[tri[0]] + v[tri[1]] + v[tri[2]]) < 0) std::swap(tri[1], tri[2]);
  }
  const int waves = rng.UniformInt(3, 8);
  std::vector<Eigen::Vector3f> freq(waves);
  std::vector<float> amp(waves), phase(waves);
  float amp_sum = 0;
  for (int k = 0; k < waves; ++k) {
    Eigen::Vector3f dir(rng.Normal(), rng.Normal(), rng.Normal());
    freq[k] = dir.normalized() * static_cast<float>(rng.Uniform(1.0, 4.5));
    amp[k] = static_cast<float>(rng.Uniform(0.2, 1.0));
    phase[k] = static_cast<float>(rng.Uniform(0, 2 * M_PI));
    amp_sum += amp[k];
  }
  const Eigen::Vector3f stretch(rng.Uniform(0.6, 1.4), rng.Uniform(0.6, 1.4), rng.Uniform(0.6, 1.4));
  MeshData mesh;
  for (const auto& dir : v) {
    float r = 0;
    for (int k = 0; k < waves; ++k) r += amp[k] * std::sin(freq[k].dot(dir) + phase[k]);
    r = std::max(0.3f, 1 + roughness * r / amp_sum);
    mesh.vertices.push_back(radius * r * dir.cwiseProduct(stretch));
  }
  mesh.triangles = f;
  ComputeVertexNormals(&mesh);
  return mesh;
}

MeshData MakePlane(float width, float height) {
  THROW_CHECK(width > 0 && height > 0);
  MeshData mesh;
  AddQuadFace(&mesh, Eigen::Vector3f::Zero(), 0.5f * width * Eigen::Vector3f::UnitX(),
              0.5f * height * Eigen::Vector3f::UnitY());
  for (auto& n : mesh.normals) n = Eigen::Vector3f::UnitZ();
  return mesh;
}

MeshData MakeRoom(const Eigen::Vector3f& size) {
  MeshData mesh = MakeBox(size);
  for (auto& tri : mesh.triangles) std::swap(tri[1], tri[2]);
  for (auto& n : mesh.normals) n = -n;
  return mesh;
}

void ComputeVertexNormals(MeshData* mesh) {
  mesh->normals.assign(mesh->vertices.size(), Eigen::Vector3f::Zero());
  for (const auto& tri : mesh->triangles) {
    const Eigen::Vector3f n = (mesh->vertices[tri[1]] - mesh->vertices[tri[0]])
                                  .cross(mesh->vertices[tri[2]] - mesh->vertices[tri[0]]);
    for (int k = 0; k < 3; ++k) mesh->normals[tri[k]] += n;
  }
  for (auto& n : mesh->normals) {
    const float len = n.norm();
    n = len > 0 ? Eigen::Vector3f(n / len) : Eigen::Vector3f::UnitZ();
  }
}

}  // namespace igev::synthetic
