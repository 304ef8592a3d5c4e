#include "io/synthetic/renderer.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <opencv2/imgproc.hpp>

#include "io/base/check.h"
#include "open3d/core/Tensor.h"
#include "open3d/t/geometry/RaycastingScene.h"

namespace igev::synthetic {
namespace {

namespace o3c = open3d::core;

// The rays of a (possibly supersampled) pixel grid and what they hit.
struct CastResult {
  int width = 0;
  int height = 0;
  float mean_focal = 1;        // sqrt(fx fy) at this resolution, for texture footprints
  Eigen::Vector3f origin;      // camera centre (world)
  std::vector<float> rays;     // 6 floats per ray: origin, direction (camera z component 1)
  o3c::Tensor t_hit, geometry_ids, primitive_ids, primitive_uvs, primitive_normals;
};

Eigen::Vector2f SurfaceCoordinates(const SceneObject& object, const Eigen::Vector3f& p, const Eigen::Vector3f& n) {
  constexpr float kPi = static_cast<float>(M_PI);
  switch (object.mapping) {
    case TextureMapping::kCube: {
      int axis;
      n.cwiseAbs().maxCoeff(&axis);
      if (axis == 0) return {p.y(), p.z()};
      if (axis == 1) return {p.x(), p.z()};
      return {p.x(), p.y()};
    }
    case TextureMapping::kSpherical: {
      const float r = std::max(p.norm(), 1e-12f);
      const float lon = std::atan2(p.y(), p.x()) + kPi;
      const float colat = std::acos(std::clamp(p.z() / r, -1.0f, 1.0f));
      return {lon * object.radius, colat * object.radius};
    }
    case TextureMapping::kCylindrical:
      if (std::abs(n.z()) > 0.7f) return {p.x(), p.y()};
      return {(std::atan2(p.y(), p.x()) + kPi) * object.radius, p.z()};
    case TextureMapping::kToroidal: {
      const float theta = std::atan2(p.y(), p.x()) + kPi;
      const float rho = std::sqrt(p.x() * p.x() + p.y() * p.y());
      const float phi = std::atan2(p.z(), rho - object.major_radius) + kPi;
      return {theta * object.major_radius, phi * object.radius};
    }
  }
  return {0, 0};
}

}  // namespace

struct Renderer::Impl {
  Scene scene;
  int num_threads = 0;
  open3d::t::geometry::RaycastingScene raycaster;
  std::vector<int> object_of_geometry;
  std::vector<std::vector<Eigen::Vector3f>> world_normals;  // per object, per vertex

  Impl(const Scene& s, int threads) : scene(s), num_threads(threads), raycaster(threads) {}

  CastResult Cast(const PinholeCamera& camera, int s) {
    THROW_CHECK(camera.width > 0 && camera.height > 0);
    CastResult result;
    result.width = camera.width * s;
    result.height = camera.height * s;
    // Sub-pixel i of a pixel grid refined s times sits at (i + 0.5) / s - 0.5 in 1x pixel coordinates.
    Eigen::Matrix3d K = camera.K;
    K.row(0) *= s;
    K.row(1) *= s;
    K(0, 2) += 0.5 * (s - 1);
    K(1, 2) += 0.5 * (s - 1);
    K(2, 2) = 1;
    result.mean_focal = static_cast<float>(std::sqrt(K(0, 0) * K(1, 1)));
    const Eigen::Matrix3d K_inv = K.inverse();
    const Eigen::Matrix3d world_from_cam = camera.R().transpose();
    const Eigen::Vector3d centre = camera.Center();
    result.origin = centre.cast<float>();
    result.rays.resize(static_cast<size_t>(result.width) * result.height * 6);
    for (int row = 0; row < result.height; ++row) {
      for (int col = 0; col < result.width; ++col) {
        Eigen::Vector3d d = K_inv * Eigen::Vector3d(col, row, 1);
        d /= d.z();  // unit camera z, so that t_hit is the z-depth
        const Eigen::Vector3d w = world_from_cam * d;
        float* ray = &result.rays[(static_cast<size_t>(row) * result.width + col) * 6];
        ray[0] = static_cast<float>(centre.x());
        ray[1] = static_cast<float>(centre.y());
        ray[2] = static_cast<float>(centre.z());
        ray[3] = static_cast<float>(w.x());
        ray[4] = static_cast<float>(w.y());
        ray[5] = static_cast<float>(w.z());
      }
    }
    const o3c::Tensor rays(result.rays, {result.height, result.width, 6}, o3c::Float32);
    auto hits = raycaster.CastRays(rays, num_threads);
    result.t_hit = hits["t_hit"].Contiguous();
    result.geometry_ids = hits["geometry_ids"].Contiguous();
    result.primitive_ids = hits["primitive_ids"].Contiguous();
    result.primitive_uvs = hits["primitive_uvs"].Contiguous();
    result.primitive_normals = hits["primitive_normals"].Contiguous();
    return result;
  }

  // Depth and object ids of a cast.
  void DepthAndIds(const CastResult& cast, cv::Mat* depth, cv::Mat* ids) const {
    *depth = cv::Mat(cast.height, cast.width, CV_32F, cv::Scalar(0));
    *ids = cv::Mat(cast.height, cast.width, CV_32S, cv::Scalar(-1));
    const float* t = cast.t_hit.GetDataPtr<float>();
    const uint32_t* g = cast.geometry_ids.GetDataPtr<uint32_t>();
    const uint32_t invalid = open3d::t::geometry::RaycastingScene::INVALID_ID();
    for (int i = 0; i < cast.width * cast.height; ++i) {
      if (g[i] == invalid || !std::isfinite(t[i])) continue;
      depth->ptr<float>()[i] = t[i];
      ids->ptr<int>()[i] = object_of_geometry[g[i]];
    }
  }
};

bool RenderOptions::Check() const { return supersample >= 1 && supersample <= 4 && num_threads >= 0; }

Renderer::Renderer(const Scene& scene, int num_threads) : impl_(std::make_unique<Impl>(scene, num_threads)) {
  for (size_t i = 0; i < impl_->scene.objects.size(); ++i) {
    const SceneObject& object = impl_->scene.objects[i];
    THROW_CHECK(object.texture != nullptr) << "object " << i << " has no texture";
    THROW_CHECK_EQ(object.mesh.normals.size(), object.mesh.vertices.size());
    std::vector<float> vertices;
    vertices.reserve(object.mesh.vertices.size() * 3);
    std::vector<Eigen::Vector3f> normals;
    for (size_t v = 0; v < object.mesh.vertices.size(); ++v) {
      const Eigen::Vector3f p = object.world_from_object * object.mesh.vertices[v] + object.position;
      vertices.insert(vertices.end(), {p.x(), p.y(), p.z()});
      normals.push_back(object.world_from_object * object.mesh.normals[v]);
    }
    std::vector<uint32_t> triangles;
    triangles.reserve(object.mesh.triangles.size() * 3);
    for (const auto& tri : object.mesh.triangles) {
      for (int k = 0; k < 3; ++k) triangles.push_back(static_cast<uint32_t>(tri[k]));
    }
    const int64_t nv = static_cast<int64_t>(object.mesh.vertices.size());
    const int64_t nt = static_cast<int64_t>(object.mesh.triangles.size());
    const uint32_t id = impl_->raycaster.AddTriangles(o3c::Tensor(vertices, {nv, 3}, o3c::Float32),
                                                      o3c::Tensor(triangles, {nt, 3}, o3c::UInt32));
    if (impl_->object_of_geometry.size() <= id) impl_->object_of_geometry.resize(id + 1, -1);
    impl_->object_of_geometry[id] = static_cast<int>(i);
    impl_->world_normals.push_back(std::move(normals));
  }
}

Renderer::~Renderer() = default;

const Scene& Renderer::scene() const { return impl_->scene; }

cv::Mat Renderer::RenderDepth(const PinholeCamera& camera) const {
  const CastResult cast = impl_->Cast(camera, 1);
  cv::Mat depth, ids;
  impl_->DepthAndIds(cast, &depth, &ids);
  return depth;
}

GeometryBuffer Renderer::Trace(const PinholeCamera& camera, const RenderOptions& options) const {
  THROW_CHECK(options.Check()) << "invalid RenderOptions";
  const int s = options.supersample;
  const CastResult cast = impl_->Cast(camera, s);
  GeometryBuffer g;
  g.supersample = s;
  const cv::Size size(cast.width, cast.height);
  g.points = cv::Mat(size, CV_32FC3, cv::Scalar::all(0));
  g.normals = cv::Mat(size, CV_32FC3, cv::Scalar::all(0));
  g.geometric_normals = cv::Mat(size, CV_32FC3, cv::Scalar::all(0));
  g.albedo = cv::Mat(size, CV_32FC3, cv::Scalar::all(0));
  g.hit = cv::Mat(size, CV_8U, cv::Scalar(0));
  const float* t_hit = cast.t_hit.GetDataPtr<float>();
  const uint32_t* gid = cast.geometry_ids.GetDataPtr<uint32_t>();
  const uint32_t* pid = cast.primitive_ids.GetDataPtr<uint32_t>();
  const float* uvs = cast.primitive_uvs.GetDataPtr<float>();
  const float* face_normals = cast.primitive_normals.GetDataPtr<float>();
  const uint32_t invalid = open3d::t::geometry::RaycastingScene::INVALID_ID();
  const Impl& impl = *impl_;
  cv::parallel_for_(cv::Range(0, cast.height), [&](const cv::Range& rows) {
    for (int row = rows.start; row < rows.end; ++row) {
      for (int col = 0; col < cast.width; ++col) {
        const size_t i = static_cast<size_t>(row) * cast.width + col;
        if (gid[i] == invalid || !std::isfinite(t_hit[i])) continue;
        const int obj_index = impl.object_of_geometry[gid[i]];
        const SceneObject& object = impl.scene.objects[obj_index];
        const Eigen::Vector3f dir(cast.rays[i * 6 + 3], cast.rays[i * 6 + 4], cast.rays[i * 6 + 5]);
        const Eigen::Vector3f dir_unit = dir.normalized();
        const Eigen::Vector3f p = cast.origin + t_hit[i] * dir;
        Eigen::Vector3f n_g(face_normals[i * 3], face_normals[i * 3 + 1], face_normals[i * 3 + 2]);
        n_g.normalize();
        const Eigen::Vector3i& tri = object.mesh.triangles[pid[i]];
        const auto& vn = impl.world_normals[obj_index];
        const float bu = uvs[i * 2], bv = uvs[i * 2 + 1];
        Eigen::Vector3f n_s = (1 - bu - bv) * vn[tri[0]] + bu * vn[tri[1]] + bv * vn[tri[2]];
        n_s.normalize();
        const bool back = n_g.dot(dir_unit) > 0;  // surfaces seen from behind are shaded from that side
        if (back) {
          n_g = -n_g;
          n_s = -n_s;
        }
        if (n_s.dot(dir_unit) >= 0) n_s = n_g;  // interpolated normal turned away at a silhouette
        // Texture lookup in the object frame, so the pattern is glued to the surface.
        const Eigen::Vector3f p_obj = object.ToObject(p);
        const Eigen::Vector3f n_obj = object.world_from_object.transpose() * n_g;
        const Eigen::Vector2f st = SurfaceCoordinates(object, p_obj, n_obj);
        const float ca = std::cos(object.texture_angle), sa = std::sin(object.texture_angle);
        const float u = (ca * st.x() - sa * st.y()) * object.texels_per_unit.x() + object.texture_offset.x();
        const float v = (sa * st.x() + ca * st.y()) * object.texels_per_unit.y() + object.texture_offset.y();
        float lod = 0;
        if (options.mipmap) {
          // World length one pixel covers on the surface: z / f, stretched by the viewing angle
          // (square root: a compromise between blur along and aliasing across the slant).
          const float cos_view = std::max(std::abs(n_g.dot(dir_unit)), 0.05f);
          const float footprint = t_hit[i] / cast.mean_focal / std::sqrt(cos_view);
          const float density = 0.5f * (object.texels_per_unit.x() + object.texels_per_unit.y());
          lod = std::max(0.0f, std::log2(std::max(footprint * density, 1e-6f)));
        }
        const Eigen::Vector3f albedo = object.texture->Sample(u, v, lod).cwiseProduct(object.tint);
        g.points.at<cv::Vec3f>(row, col) = cv::Vec3f(p.x(), p.y(), p.z());
        g.normals.at<cv::Vec3f>(row, col) = cv::Vec3f(n_s.x(), n_s.y(), n_s.z());
        g.geometric_normals.at<cv::Vec3f>(row, col) = cv::Vec3f(n_g.x(), n_g.y(), n_g.z());
        g.albedo.at<cv::Vec3f>(row, col) = cv::Vec3f(albedo.x(), albedo.y(), albedo.z());
        g.hit.at<uint8_t>(row, col) = 1;
      }
    }
  });
  if (s == 1) {
    impl_->DepthAndIds(cast, &g.depth, &g.object_ids);
  } else {
    const CastResult centre = impl_->Cast(camera, 1);
    impl_->DepthAndIds(centre, &g.depth, &g.object_ids);
  }
  return g;
}

cv::Mat Renderer::Shade(const GeometryBuffer& g, const Lighting& lighting, const RenderOptions& options) const {
  const int width = g.albedo.cols, height = g.albedo.rows;
  std::vector<int> hits;
  for (int i = 0; i < width * height; ++i) {
    if (g.hit.ptr<uint8_t>()[i]) hits.push_back(i);
  }
  const auto* points = g.points.ptr<cv::Vec3f>();
  const auto* normals = g.normals.ptr<cv::Vec3f>();
  const auto* face_normals = g.geometric_normals.ptr<cv::Vec3f>();
  // Irradiance per hit pixel, starting from the ambient term.
  std::vector<Eigen::Vector3f> irradiance(hits.size(), lighting.ambient);
  for (const Light& light : lighting.lights) {
    std::vector<float> rays(hits.size() * 6);
    std::vector<float> cos_term(hits.size(), 0);
    std::vector<float> falloff(hits.size(), 1);
    for (size_t k = 0; k < hits.size(); ++k) {
      const cv::Vec3f& pc = points[hits[k]];
      const Eigen::Vector3f p(pc[0], pc[1], pc[2]);
      const Eigen::Vector3f n_s(normals[hits[k]][0], normals[hits[k]][1], normals[hits[k]][2]);
      const Eigen::Vector3f n_g(face_normals[hits[k]][0], face_normals[hits[k]][1], face_normals[hits[k]][2]);
      Eigen::Vector3f to_light = light.directional ? light.vector : Eigen::Vector3f(light.vector - p);
      const float distance = to_light.norm();
      const Eigen::Vector3f l = to_light / std::max(distance, 1e-12f);
      // A light behind the face lights nothing, whatever the interpolated normal says.
      if (n_g.dot(l) > 0) cos_term[k] = std::max(0.0f, n_s.dot(l));
      if (!light.directional && light.falloff_distance > 0) {
        const float q = distance / light.falloff_distance;
        falloff[k] = 1 / (1 + q * q);
      }
      // Offset the origin off the surface, proportionally to the hit's distance from the camera.
      const float eps = 2e-4f * std::max(1.0f, (p - impl_->scene.focus).norm() + impl_->scene.radius);
      const Eigen::Vector3f o = p + eps * n_g;
      const Eigen::Vector3f d = light.directional ? l : Eigen::Vector3f(light.vector - o);
      float* ray = &rays[k * 6];
      ray[0] = o.x(); ray[1] = o.y(); ray[2] = o.z();
      ray[3] = d.x(); ray[4] = d.y(); ray[5] = d.z();
    }
    std::vector<bool> occluded(hits.size(), false);
    if (options.shadows && !hits.empty()) {
      const o3c::Tensor tensor(rays, {static_cast<int64_t>(hits.size()), 6}, o3c::Float32);
      const float tfar = light.directional ? std::numeric_limits<float>::infinity() : 0.999f;
      const o3c::Tensor result = impl_->raycaster.TestOcclusions(tensor, 0.0f, tfar, impl_->num_threads).Contiguous();
      const bool* flags = result.GetDataPtr<bool>();
      for (size_t k = 0; k < hits.size(); ++k) occluded[k] = flags[k];
    }
    for (size_t k = 0; k < hits.size(); ++k) {
      if (!occluded[k]) irradiance[k] += light.intensity * (cos_term[k] * falloff[k]);
    }
  }
  cv::Mat radiance(height, width, CV_32FC3, cv::Scalar::all(0));
  for (size_t k = 0; k < hits.size(); ++k) {
    const cv::Vec3f& a = g.albedo.ptr<cv::Vec3f>()[hits[k]];
    radiance.ptr<cv::Vec3f>()[hits[k]] =
        cv::Vec3f(a[0] * irradiance[k].x(), a[1] * irradiance[k].y(), a[2] * irradiance[k].z());
  }
  if (g.supersample > 1) {
    cv::resize(radiance, radiance, cv::Size(width / g.supersample, height / g.supersample), 0, 0, cv::INTER_AREA);
  }
  return radiance;
}

RenderedView Renderer::Render(const PinholeCamera& camera, const Lighting& lighting,
                              const RenderOptions& options) const {
  const GeometryBuffer g = Trace(camera, options);
  RenderedView view;
  view.radiance = Shade(g, lighting, options);
  view.depth = g.depth;
  view.object_ids = g.object_ids;
  return view;
}

}  // namespace igev::synthetic
