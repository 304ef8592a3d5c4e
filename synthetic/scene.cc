#include "synthetic/scene.h"

#include <algorithm>
#include <cmath>

#include <Eigen/Geometry>

#include "io/base/check.h"

namespace igev::synthetic {
namespace {

Eigen::Matrix3f RandomRotation(Rng& rng) {
  Eigen::Quaternionf q(rng.Normal(), rng.Normal(), rng.Normal(), rng.Normal());
  if (q.norm() < 1e-6f) q = Eigen::Quaternionf::Identity();
  return q.normalized().toRotationMatrix();
}

// Rotation whose columns are the object's x, y, z axes in the world.
Eigen::Matrix3f FrameFromAxes(const Eigen::Vector3f& x, const Eigen::Vector3f& y) {
  Eigen::Matrix3f r;
  r.col(0) = x.normalized();
  r.col(1) = y.normalized();
  r.col(2) = r.col(0).cross(r.col(1));
  return r;
}

Eigen::Vector3f RandomTint(Rng& rng) {
  const Eigen::Vector3f color(rng.Uniform(), rng.Uniform(), rng.Uniform());
  const float mix = static_cast<float>(rng.Uniform(0.0, 0.5));
  const float brightness = static_cast<float>(rng.Uniform(0.7, 1.1));
  return brightness * ((1 - mix) * Eigen::Vector3f::Ones() + mix * color);
}

// Number of texture repeats along a closed loop of length `circumference`, for a wanted density.
float QuantiseDensity(float density, float circumference, int texture_size, bool mirror) {
  const int step = mirror ? 2 : 1;  // mirrored repeat has period 2 * size
  const float repeats = std::max<float>(step, step * std::round(density * circumference / (step * texture_size)));
  return repeats * texture_size / circumference;
}

// single_tile: the tile covers 1 to 2.5 extents and closed loops hold the fewest repeats (see
// TabletopSceneOptions::single_tile); the random draws are the same either way.
// patches > 0: a patchwork texture (TextureBank::DrawPatchwork).
void AssignTexture(SceneObject* object, float extent, TextureBank& bank, Rng& rng, bool single_tile = false,
                   int patches = 0) {
  object->texture = patches > 0 ? bank.DrawPatchwork(patches, rng) : bank.Draw(rng);
  const int size = object->texture->size();
  // One texture tile covers between 0.3 and 2.5 object extents: from fine to coarse detail.
  const float density = static_cast<float>(size / (extent * rng.LogUniform(single_tile ? 1.0 : 0.3, 2.5)));
  // Around a closed loop the fewest repeats QuantiseDensity allows (one, or two mirrored halves).
  const float loop_density = single_tile ? 0.0f : density;
  object->texels_per_unit = Eigen::Vector2f::Constant(density);
  object->texture_angle = static_cast<float>(rng.Uniform(0, 2 * M_PI));
  object->texture_offset = Eigen::Vector2f(rng.Uniform(0, size), rng.Uniform(0, size));
  object->tint = RandomTint(rng);
  const bool mirror = object->texture->name().rfind("procedural", 0) != 0;
  const float two_pi = static_cast<float>(2 * M_PI);
  switch (object->mapping) {
    case TextureMapping::kCube: break;
    case TextureMapping::kSpherical:
    case TextureMapping::kCylindrical:
      object->texture_angle = 0;  // rotated coordinates would break the seam alignment
      object->texels_per_unit.x() = QuantiseDensity(loop_density, two_pi * object->radius, size, mirror);
      break;
    case TextureMapping::kToroidal:
      object->texture_angle = 0;
      object->texels_per_unit.x() = QuantiseDensity(loop_density, two_pi * object->major_radius, size, mirror);
      object->texels_per_unit.y() = QuantiseDensity(loop_density, two_pi * object->radius, size, mirror);
      break;
  }
}

void ScaleObject(SceneObject* object, float scale) {
  for (auto& v : object->mesh.vertices) v *= scale;
  object->position *= scale;
  object->texels_per_unit /= scale;
  object->radius *= scale;
  object->major_radius *= scale;
}

ShapeKind RandomShape(Rng& rng) {
  // box 25%, sphere 15%, cylinder 20%, torus 10%, blob 30%
  const double u = rng.Uniform();
  if (u < 0.25) return ShapeKind::kBox;
  if (u < 0.40) return ShapeKind::kSphere;
  if (u < 0.60) return ShapeKind::kCylinder;
  if (u < 0.70) return ShapeKind::kTorus;
  return ShapeKind::kBlob;
}

SceneObject MakePlaneObject(float width, float height, const Eigen::Matrix3f& rotation,
                            const Eigen::Vector3f& position, TextureBank& bank, Rng& rng, bool single_tile = false,
                            int patches = 0) {
  SceneObject object;
  object.shape = ShapeKind::kPlane;
  object.mesh = MakePlane(width, height);
  object.world_from_object = rotation;
  object.position = position;
  object.mapping = TextureMapping::kCube;
  // Drawn with single_tile too, so the number stream is the same either way.
  const float extent = std::min(width, height) * static_cast<float>(rng.Uniform(0.1, 0.35));
  AssignTexture(&object, single_tile ? std::max(width, height) : extent, bank, rng, single_tile, patches);
  return object;
}

// A depth between the options' bounds with its inverse uniform, so disparities are spread evenly.
float DrawFlyingDepth(const FlyingSceneOptions& options, Rng& rng) {
  return static_cast<float>(1.0 / rng.Uniform(1.0 / options.max_depth, 1.0 / options.min_depth));
}

}  // namespace

float Lighting::NominalExposure() const {
  float total = ambient.mean();
  for (const Light& light : lights) total += 0.7f * light.intensity.mean() * (light.directional ? 1.0f : 0.5f);
  return 0.8f / std::max(total, 1e-3f);
}

size_t Scene::num_triangles() const {
  size_t n = 0;
  for (const auto& object : objects) n += object.mesh.num_triangles();
  return n;
}

SceneObject RandomObject(ShapeKind shape, float min_size, float max_size, TextureBank& bank, Rng& rng,
                         bool single_tile) {
  THROW_CHECK(min_size > 0 && min_size <= max_size);
  const float s = static_cast<float>(rng.LogUniform(min_size, max_size * 1.000001));
  SceneObject object;
  object.shape = shape;
  switch (shape) {
    case ShapeKind::kBox: {
      Eigen::Vector3f dims(rng.Uniform(0.25, 1), rng.Uniform(0.25, 1), rng.Uniform(0.25, 1));
      dims *= s / dims.maxCoeff();
      object.mesh = MakeBox(dims);
      object.mapping = TextureMapping::kCube;
      break;
    }
    case ShapeKind::kSphere:
      object.radius = s / 2;
      object.mesh = MakeSphere(object.radius, 64);
      object.mapping = TextureMapping::kSpherical;
      break;
    case ShapeKind::kCylinder: {
      object.radius = 0.5f * s * static_cast<float>(rng.Uniform(0.3, 1.0));
      const float height = s * static_cast<float>(rng.Uniform(0.3, 1.0));
      object.mesh = MakeCylinder(object.radius, height, 64);
      object.mapping = TextureMapping::kCylindrical;
      break;
    }
    case ShapeKind::kTorus:
      object.major_radius = 0.35f * s;
      object.radius = object.major_radius * static_cast<float>(rng.Uniform(0.2, 0.5));
      object.mesh = MakeTorus(object.major_radius, object.radius, 64, 24);
      object.mapping = TextureMapping::kToroidal;
      break;
    case ShapeKind::kBlob:
      object.radius = s / 2;
      object.mesh = MakeBlob(object.radius, static_cast<float>(rng.Uniform(0.1, 0.5)), 4, rng);
      object.mapping = TextureMapping::kSpherical;
      break;
    case ShapeKind::kPlane:
    case ShapeKind::kRoom:
      THROW_CHECK(false) << "planes and rooms are not random objects";
  }
  object.world_from_object = RandomRotation(rng);
  AssignTexture(&object, s, bank, rng, single_tile);
  return object;
}

bool TabletopSceneOptions::Check() const {
  return min_objects >= 0 && min_objects <= max_objects && cluster_radius > 0 && min_object_size > 0 &&
         min_object_size <= max_object_size && floating_probability >= 0 && floating_probability <= 1 &&
         floor_size > 2 * cluster_radius && backdrop_patches >= 0 && min_walls >= 0 && min_walls <= max_walls &&
         max_walls <= 4 && scale > 0;
}

Scene GenerateTabletopScene(const TabletopSceneOptions& options, TextureBank& bank, Rng& rng) {
  THROW_CHECK(options.Check()) << "invalid TabletopSceneOptions";
  Scene scene;
  const float half = 0.5f * options.floor_size;
  scene.objects.push_back(MakePlaneObject(options.floor_size, options.floor_size, Eigen::Matrix3f::Identity(),
                                          Eigen::Vector3f::Zero(), bank, rng, options.single_tile,
                                          options.backdrop_patches));
  const int walls = rng.UniformInt(options.min_walls, options.max_walls);
  const double first_azimuth = rng.Uniform(0, 2 * M_PI);
  for (int w = 0; w < walls; ++w) {
    const double azimuth = first_azimuth + w * M_PI / 2;
    const Eigen::Vector3f out(std::cos(azimuth), std::sin(azimuth), 0);
    const float height = options.floor_size * static_cast<float>(rng.Uniform(0.2, 0.5));
    // Plane x along the wall, y up, normal (x cross y) pointing back at the origin.
    const Eigen::Vector3f along = out.cross(Eigen::Vector3f::UnitZ());
    const Eigen::Matrix3f rotation = FrameFromAxes(along, Eigen::Vector3f::UnitZ());
    scene.objects.push_back(MakePlaneObject(options.floor_size, height, rotation,
                                            out * half + Eigen::Vector3f(0, 0, 0.5f * height), bank, rng,
                                            options.single_tile, (options.backdrop_patches + 1) / 2));
  }
  const int n = rng.UniformInt(options.min_objects, options.max_objects);
  for (int i = 0; i < n; ++i) {
    SceneObject object = RandomObject(RandomShape(rng), options.min_object_size, options.max_object_size, bank, rng,
                                      options.single_tile);
    const double r = options.cluster_radius * std::sqrt(rng.Uniform());
    const double phi = rng.Uniform(0, 2 * M_PI);
    float min_z = 1e30f;
    for (const auto& v : object.mesh.vertices) min_z = std::min(min_z, (object.world_from_object * v).z());
    const bool floating = rng.Bernoulli(options.floating_probability);
    const float lift = floating ? options.cluster_radius * static_cast<float>(rng.Uniform(0.2, 0.8)) : 0.0f;
    object.position = Eigen::Vector3f(static_cast<float>(r * std::cos(phi)), static_cast<float>(r * std::sin(phi)),
                                      -min_z + lift - 0.01f * options.min_object_size);
    scene.objects.push_back(std::move(object));
  }
  scene.focus = Eigen::Vector3f(0, 0, 0.2f * options.cluster_radius);
  scene.radius = options.cluster_radius + 0.5f * options.max_object_size;
  if (options.scale != 1.0f) {
    for (auto& object : scene.objects) ScaleObject(&object, options.scale);
    scene.focus *= options.scale;
    scene.radius *= options.scale;
  }
  return scene;
}

bool FlyingSceneOptions::Check() const {
  return min_objects >= 0 && min_objects <= max_objects && min_depth > 0 && min_depth < max_depth &&
         fov_degrees > 5 && fov_degrees < 170 && aspect > 0 && scale > 0 &&
         max_slanted_planes >= 0;
}

Scene GenerateFlyingScene(const FlyingSceneOptions& options, TextureBank& bank, Rng& rng) {
  THROW_CHECK(options.Check()) << "invalid FlyingSceneOptions";
  Scene scene;
  // Room walls well beyond the farthest object; each wall its own texture.
  const float half = 1.6f * options.max_depth;
  const Eigen::Vector3f ex = Eigen::Vector3f::UnitX(), ey = Eigen::Vector3f::UnitY(), ez = Eigen::Vector3f::UnitZ();
  const std::vector<std::pair<Eigen::Vector3f, Eigen::Vector3f>> walls = {
      {ex, ey}, {-ex, ez}, {ey, ez}, {-ey, ex}, {ez, ex}, {-ez, ey}};
  for (const auto& [n, u] : walls) {
    // Plane normal (x cross y) must point into the room, i.e. along -n.
    const Eigen::Vector3f v = (-n).cross(u);
    scene.objects.push_back(MakePlaneObject(2 * half, 2 * half, FrameFromAxes(u, v), n * half, bank, rng));
  }
  const float tan_x = std::tan(0.5f * options.fov_degrees * static_cast<float>(M_PI) / 180);
  const float tan_y = tan_x / options.aspect;
  const int count = rng.UniformInt(options.min_objects, options.max_objects);
  for (int i = 0; i < count; ++i) {
    const float depth = DrawFlyingDepth(options, rng);
    const float x = depth * tan_x * static_cast<float>(rng.Uniform(-1.2, 1.2));
    const float y = depth * tan_y * static_cast<float>(rng.Uniform(-1.2, 1.2));
    const float size = depth * static_cast<float>(rng.LogUniform(0.08, 0.5));
    SceneObject object = RandomObject(RandomShape(rng), 0.6f * size, size, bank, rng);
    object.position = Eigen::Vector3f(x, depth, -y);  // camera x right, y down, z forward = world +y
    scene.objects.push_back(std::move(object));
  }
  if (options.max_slanted_planes > 0) {
    Rng plane_rng = rng.Fork(0x51a7);  // its own stream: the objects above do not change
    const int planes = plane_rng.UniformInt(0, options.max_slanted_planes);
    for (int i = 0; i < planes; ++i) {
      const float depth = DrawFlyingDepth(options, plane_rng);
      const float x = depth * tan_x * static_cast<float>(plane_rng.Uniform(-0.9, 0.9));
      const float y = depth * tan_y * static_cast<float>(plane_rng.Uniform(-0.9, 0.9));
      const float width = 2 * depth * tan_x * static_cast<float>(plane_rng.LogUniform(0.3, 1.2));
      const float height = 2 * depth * tan_y * static_cast<float>(plane_rng.LogUniform(0.3, 1.2));
      // Plane x = world x, plane y = world z (up): its normal x cross y = -y faces the camera; then
      // turned about the vertical (yaw) and the horizontal (pitch) axis, so it still faces the camera.
      const float yaw = static_cast<float>(plane_rng.Uniform(-70, 70) * M_PI / 180);
      const float pitch = static_cast<float>(plane_rng.Uniform(-55, 55) * M_PI / 180);
      // No corner nearer than half the centre's depth (each turn brings one at most a quarter nearer):
      // with the baseline set by the nearest surface, a board reaching the camera would squeeze every
      // other disparity to nothing.
      const float w = std::min(width, 0.5f * depth / std::max(std::abs(std::sin(yaw)), 1e-3f));
      const float h = std::min(height, 0.5f * depth / std::max(std::abs(std::sin(pitch)), 1e-3f));
      const Eigen::Matrix3f tilt = (Eigen::AngleAxisf(yaw, Eigen::Vector3f::UnitZ()) *
                                    Eigen::AngleAxisf(pitch, Eigen::Vector3f::UnitX())).toRotationMatrix();
      scene.objects.push_back(MakePlaneObject(w, h, tilt * FrameFromAxes(ex, ez),
                                              Eigen::Vector3f(x, depth, -y), bank, plane_rng));
    }
  }
  scene.focus = Eigen::Vector3f(0, 0.5f * (options.min_depth + options.max_depth), 0);
  scene.radius = options.max_depth;
  if (options.scale != 1.0f) {
    for (auto& object : scene.objects) ScaleObject(&object, options.scale);
    scene.focus *= options.scale;
    scene.radius *= options.scale;
  }
  return scene;
}

Lighting RandomLighting(const Scene& scene, bool point_lights, Rng& rng) {
  Lighting lighting;
  const Eigen::Vector3f warmth(1 + rng.Uniform(-0.12, 0.12), 1, 1 + rng.Uniform(-0.12, 0.12));
  lighting.ambient = static_cast<float>(rng.Uniform(0.12, 0.45)) * warmth;
  const int n = rng.UniformInt(1, 2);
  for (int i = 0; i < n; ++i) {
    Light light;
    const float strength = static_cast<float>(rng.Uniform(0.5, 1.0) * (i == 0 ? 1.0 : 0.5));
    const Eigen::Vector3f tint(1 + rng.Uniform(-0.1, 0.1), 1, 1 + rng.Uniform(-0.1, 0.1));
    light.intensity = strength * tint.cwiseProduct(warmth);
    if (point_lights) {
      light.directional = false;
      light.vector = scene.focus + scene.radius * Eigen::Vector3f(rng.Uniform(-0.6, 0.6), rng.Uniform(-0.9, 0.3),
                                                                  rng.Uniform(-0.3, 0.6));
      light.falloff_distance = scene.radius;
    } else {
      const double elevation = rng.Uniform(20, 80) * M_PI / 180;
      const double azimuth = rng.Uniform(0, 2 * M_PI);
      light.vector = Eigen::Vector3f(std::cos(elevation) * std::cos(azimuth),
                                     std::cos(elevation) * std::sin(azimuth), std::sin(elevation));
    }
    lighting.lights.push_back(light);
  }
  return lighting;
}

}  // namespace igev::synthetic
