// Ray-casting renderer with exact ground truth, on Embree 3 (CPU). Open3D's RaycastingScene, which
// wraps the same Embree, finds no hits with Debian's Embree build (see embree_api.h), so the renderer
// calls Embree itself; Embree's library comes with Open3D, no extra package is needed.
//
// How a view is made:
//   1. One primary ray per pixel (or s x s per pixel with supersampling) from the camera centre through
//      K^-1 (col, row, 1), expressed in the world. The direction has camera-frame z = 1, so the hit
//      distance Embree returns IS the z-depth: the depth ground truth is exact for the triangle meshes
//      (float32 precision), with no rasterisation or interpolation. With supersampling the colour is
//      the box-filtered average of the sub-rays, while depth, ids and masks come from a separate cast
//      of the 1x pixel-centre rays, so they stay exact.
//   2. Per hit: the object (geometry id), the shading normal (vertex normals interpolated with the hit's
//      barycentrics), the albedo from the object's texture at coordinates computed from the hit point
//      in the object frame (planar / spherical / cylindrical / toroidal projection) with a mip level
//      from the pixel footprint.
//   3. Shading: Lambertian, albedo * (ambient + sum_l I_l max(0, n.l) * visible_l * falloff_l), where
//      visibility is a second ray cast towards each light (hard shadows). Lambertian shading does not
//      depend on the viewpoint, so a noise-free render is photo-consistent across views up to texture
//      filtering, which the warping test checks.
// Camera effects (noise, blur, JPEG, exposure, gamma) are applied afterwards (camera_effects.h).
#pragma once

#include <memory>

#include <opencv2/core.hpp>

#include "synthetic/camera.h"
#include "synthetic/scene.h"

namespace igev::synthetic {

struct RenderOptions {
  // Rays per pixel along each axis (1..4); the colour is their box-filtered average.
  int supersample = 1;
  // Cast shadow rays towards every light.
  bool shadows = true;
  // Choose the texture mip level from the pixel footprint (false: always the full-resolution level,
  // which aliases on distant or grazing surfaces).
  bool mipmap = true;
  // Threads for Embree and the shading loops (0 = all cores).
  int num_threads = 0;

  bool Check() const;
};

// Per-pixel surface data of one view (at supersampled resolution), reusable for several lightings.
struct GeometryBuffer {
  int supersample = 1;
  cv::Mat points;             // CV_32FC3 world hit points
  cv::Mat normals;            // CV_32FC3 world shading normals, facing the camera
  cv::Mat geometric_normals;  // CV_32FC3 world face normals, facing the camera
  cv::Mat albedo;             // CV_32FC3 linear albedo (0 where nothing was hit)
  cv::Mat hit;                // CV_8U 1 where a ray hit a surface
  // At the camera's own resolution, from pixel-centre rays:
  cv::Mat depth;              // CV_32F z-depth, 0 where nothing was hit
  cv::Mat object_ids;         // CV_32S index into Scene::objects, -1 where nothing was hit
};

struct RenderedView {
  cv::Mat radiance;    // CV_32FC3 linear radiance (before exposure and tone curve)
  cv::Mat depth;       // CV_32F z-depth, 0 = background (no surface)
  cv::Mat object_ids;  // CV_32S, -1 = background
};

class Renderer {
 public:
  // Copies the scene (textures are shared) and builds the ray-casting acceleration structure.
  explicit Renderer(const Scene& scene, int num_threads = 0);
  ~Renderer();
  Renderer(const Renderer&) = delete;
  Renderer& operator=(const Renderer&) = delete;

  GeometryBuffer Trace(const PinholeCamera& camera, const RenderOptions& options) const;
  // Radiance at the camera's resolution for one lighting.
  cv::Mat Shade(const GeometryBuffer& geometry, const Lighting& lighting, const RenderOptions& options) const;
  RenderedView Render(const PinholeCamera& camera, const Lighting& lighting, const RenderOptions& options) const;
  // Exact z-depth only (0 = background), one ray per pixel centre.
  cv::Mat RenderDepth(const PinholeCamera& camera) const;

  const Scene& scene() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace igev::synthetic
