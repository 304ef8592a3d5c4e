#include "synthetic/renderer.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include <Eigen/Geometry>
#include <Eigen/LU>
#include <opencv2/imgproc.hpp>

#include "io/base/check.h"
#include "synthetic/embree_api.h"

namespace igev::synthetic {
namespace {

constexpr uint32_t kInvalidId = RTC_INVALID_GEOMETRY_ID;

// The rays of a (possibly supersampled) pixel grid and what they hit.
struct CastResult {
  int width = 0;
  int height = 0;
  float mean_focal = 1;        // sqrt(fx fy) at this resolution, for texture footprints
  Eigen::Vector3f origin;      // camera centre (world)
  std::vector<float> rays;     // 3 floats per ray: direction (camera z component 1)
  std::vector<float> t_hit;    // z-depth of the hit, infinity for none
  std::vector<uint32_t> geometry_ids, primitive_ids;  // kInvalidId for none
  std::vector<float> uvs;      // 2 barycentrics per ray (weights of vertices 1 and 2)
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
  RTCDevice device = nullptr;
  RTCScene rtc_scene = nullptr;
  std::vector<int> object_of_geometry;
  std::vector<std::vector<Eigen::Vector3f>> world_vertices;  // per object, per vertex
  std::vector<std::vector<Eigen::Vector3f>> world_normals;

  Impl(const Scene& s, int threads) : scene(s), num_threads(threads) {
    const std::string config = threads > 0 ? "threads=" + std::to_string(threads) : std::string();
    device = rtcNewDevice(config.empty() ? nullptr : config.c_str());
    THROW_CHECK(device != nullptr) << "Embree: rtcNewDevice failed (error " << rtcGetDeviceError(nullptr) << ")";
    THROW_CHECK_EQ(rtcGetDeviceProperty(device, RTC_DEVICE_PROPERTY_VERSION_MAJOR), 3);
    rtc_scene = rtcNewScene(device);
    // Robust mode: no rays slip through the shared edges of adjacent triangles.
    rtcSetSceneFlags(rtc_scene, RTC_SCENE_FLAG_ROBUST);
    rtcSetSceneBuildQuality(rtc_scene, RTC_BUILD_QUALITY_HIGH);
  }
  ~Impl() {
    if (rtc_scene) rtcReleaseScene(rtc_scene);
    if (device) rtcReleaseDevice(device);
  }

  void Intersect(const Eigen::Vector3f& origin, const Eigen::Vector3f& dir, float* t, uint32_t* geometry,
                 uint32_t* primitive, float* u, float* v) const {
    RTCIntersectContext context;
    rtcInitIntersectContext(&context);
    RTCRayHit rh;
    rh.ray.org_x = origin.x(); rh.ray.org_y = origin.y(); rh.ray.org_z = origin.z();
    rh.ray.dir_x = dir.x(); rh.ray.dir_y = dir.y(); rh.ray.dir_z = dir.z();
    rh.ray.tnear = 0;
    rh.ray.tfar = std::numeric_limits<float>::infinity();
    rh.ray.time = 0;
    rh.ray.mask = 0xFFFFFFFFu;
    rh.ray.id = 0;
    rh.ray.flags = 0;
    rh.hit.geomID = kInvalidId;
    rh.hit.primID = kInvalidId;
    rh.hit.instID[0] = kInvalidId;
    rtcIntersect1(rtc_scene, &context, &rh);
    if (rh.hit.geomID == kInvalidId) {
      *t = std::numeric_limits<float>::infinity();
      *geometry = *primitive = kInvalidId;
      *u = *v = 0;
    } else {
      *t = rh.ray.tfar;
      *geometry = rh.hit.geomID;
      *primitive = rh.hit.primID;
      *u = rh.hit.u;
      *v = rh.hit.v;
    }
  }

  // True if anything blocks the segment origin + t dir, t in (0, tfar).
  bool Occluded(const Eigen::Vector3f& origin, const Eigen::Vector3f& dir, float tfar) const {
    RTCIntersectContext context;
    rtcInitIntersectContext(&context);
    RTCRay ray;
    ray.org_x = origin.x(); ray.org_y = origin.y(); ray.org_z = origin.z();
    ray.dir_x = dir.x(); ray.dir_y = dir.y(); ray.dir_z = dir.z();
    ray.tnear = 0;
    ray.tfar = tfar;
    ray.time = 0;
    ray.mask = 0xFFFFFFFFu;
    ray.id = 0;
    ray.flags = 0;
    rtcOccluded1(rtc_scene, &context, &ray);
    return ray.tfar < 0;  // Embree sets tfar to -inf on a hit
  }

  CastResult Cast(const PinholeCamera& camera, int s) const {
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
    result.origin = camera.Center().cast<float>();
    const size_t n = static_cast<size_t>(result.width) * result.height;
    result.rays.resize(n * 3);
    result.t_hit.resize(n);
    result.geometry_ids.resize(n);
    result.primitive_ids.resize(n);
    result.uvs.resize(n * 2);
    cv::parallel_for_(cv::Range(0, result.height), [&](const cv::Range& rows) {
      for (int row = rows.start; row < rows.end; ++row) {
        for (int col = 0; col < result.width; ++col) {
          const size_t i = static_cast<size_t>(row) * result.width + col;
          Eigen::Vector3d d = K_inv * Eigen::Vector3d(col, row, 1);
          d /= d.z();  // unit camera z, so that the hit distance is the z-depth
          const Eigen::Vector3f w = (world_from_cam * d).cast<float>();
          result.rays[i * 3] = w.x();
          result.rays[i * 3 + 1] = w.y();
          result.rays[i * 3 + 2] = w.z();
          Intersect(result.origin, w, &result.t_hit[i], &result.geometry_ids[i], &result.primitive_ids[i],
                    &result.uvs[i * 2], &result.uvs[i * 2 + 1]);
        }
      }
    });
    return result;
  }

  // Depth and object ids of a cast.
  void DepthAndIds(const CastResult& cast, cv::Mat* depth, cv::Mat* ids) const {
    *depth = cv::Mat(cast.height, cast.width, CV_32F, cv::Scalar(0));
    *ids = cv::Mat(cast.height, cast.width, CV_32S, cv::Scalar(-1));
    for (int i = 0; i < cast.width * cast.height; ++i) {
      if (cast.geometry_ids[i] == kInvalidId || !std::isfinite(cast.t_hit[i])) continue;
      depth->ptr<float>()[i] = cast.t_hit[i];
      ids->ptr<int>()[i] = object_of_geometry[cast.geometry_ids[i]];
    }
  }
};

bool RenderOptions::Check() const { return supersample >= 1 && supersample <= 4 && num_threads >= 0; }

Renderer::Renderer(const Scene& scene, int num_threads) : impl_(std::make_unique<Impl>(scene, num_threads)) {
  for (size_t i = 0; i < impl_->scene.objects.size(); ++i) {
    const SceneObject& object = impl_->scene.objects[i];
    THROW_CHECK(object.texture != nullptr) << "object " << i << " has no texture";
    THROW_CHECK_EQ(object.mesh.normals.size(), object.mesh.vertices.size());
    THROW_CHECK(!object.mesh.triangles.empty()) << "object " << i << " has no triangles";
    std::vector<Eigen::Vector3f> vertices, normals;
    for (size_t v = 0; v < object.mesh.vertices.size(); ++v) {
      vertices.push_back(object.world_from_object * object.mesh.vertices[v] + object.position);
      normals.push_back(object.world_from_object * object.mesh.normals[v]);
    }
    RTCGeometry geometry = rtcNewGeometry(impl_->device, RTC_GEOMETRY_TYPE_TRIANGLE);
    auto* vb = static_cast<float*>(rtcSetNewGeometryBuffer(geometry, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3,
                                                           3 * sizeof(float), vertices.size()));
    auto* ib = static_cast<uint32_t*>(rtcSetNewGeometryBuffer(geometry, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3,
                                                              3 * sizeof(uint32_t), object.mesh.triangles.size()));
    THROW_CHECK(vb != nullptr && ib != nullptr) << "Embree: cannot allocate geometry buffers";
    for (size_t v = 0; v < vertices.size(); ++v) {
      for (int k = 0; k < 3; ++k) vb[3 * v + k] = vertices[v][k];
    }
    for (size_t t = 0; t < object.mesh.triangles.size(); ++t) {
      for (int k = 0; k < 3; ++k) {
        const int index = object.mesh.triangles[t][k];
        THROW_CHECK(index >= 0 && static_cast<size_t>(index) < vertices.size()) << "object " << i << ": bad index";
        ib[3 * t + k] = static_cast<uint32_t>(index);
      }
    }
    rtcCommitGeometry(geometry);
    const unsigned int id = rtcAttachGeometry(impl_->rtc_scene, geometry);
    rtcReleaseGeometry(geometry);
    if (impl_->object_of_geometry.size() <= id) impl_->object_of_geometry.resize(id + 1, -1);
    impl_->object_of_geometry[id] = static_cast<int>(i);
    impl_->world_vertices.push_back(std::move(vertices));
    impl_->world_normals.push_back(std::move(normals));
  }
  rtcCommitScene(impl_->rtc_scene);
  THROW_CHECK_EQ(rtcGetDeviceError(impl_->device), RTC_ERROR_NONE) << "Embree scene build failed";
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
  const float* t_hit = cast.t_hit.data();
  const uint32_t* gid = cast.geometry_ids.data();
  const uint32_t* pid = cast.primitive_ids.data();
  const float* uvs = cast.uvs.data();
  const uint32_t invalid = kInvalidId;
  const Impl& impl = *impl_;
  cv::parallel_for_(cv::Range(0, cast.height), [&](const cv::Range& rows) {
    for (int row = rows.start; row < rows.end; ++row) {
      for (int col = 0; col < cast.width; ++col) {
        const size_t i = static_cast<size_t>(row) * cast.width + col;
        if (gid[i] == invalid || !std::isfinite(t_hit[i])) continue;
        const int obj_index = impl.object_of_geometry[gid[i]];
        const SceneObject& object = impl.scene.objects[obj_index];
        const Eigen::Vector3f dir(cast.rays[i * 3], cast.rays[i * 3 + 1], cast.rays[i * 3 + 2]);
        const Eigen::Vector3f dir_unit = dir.normalized();
        const Eigen::Vector3f p = cast.origin + t_hit[i] * dir;
        const Eigen::Vector3i& tri = object.mesh.triangles[pid[i]];
        // Face normal from the counter-clockwise vertex order (outwards), not Embree's Ng.
        const auto& wv = impl.world_vertices[obj_index];
        Eigen::Vector3f n_g = (wv[tri[1]] - wv[tri[0]]).cross(wv[tri[2]] - wv[tri[0]]);
        n_g.normalize();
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
    std::vector<uint8_t> occluded(hits.size(), 0);
    if (options.shadows && !hits.empty()) {
      const float tfar = light.directional ? std::numeric_limits<float>::infinity() : 0.999f;
      cv::parallel_for_(cv::Range(0, static_cast<int>(hits.size())), [&](const cv::Range& range) {
        for (int k = range.start; k < range.end; ++k) {
          if (cos_term[k] <= 0) continue;  // unlit anyway
          const float* ray = &rays[static_cast<size_t>(k) * 6];
          occluded[k] = impl_->Occluded(Eigen::Vector3f(ray[0], ray[1], ray[2]),
                                        Eigen::Vector3f(ray[3], ray[4], ray[5]), tfar);
        }
      });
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
