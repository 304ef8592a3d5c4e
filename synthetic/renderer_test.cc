// Depth exactness of the ray-casting renderer against analytic surfaces, its speed, and the table-top
// scenes' backdrop walls.
#include "synthetic/renderer.h"

#include <cmath>

#include <Eigen/LU>
#include <gtest/gtest.h>

#include "io/base/logging.h"
#include "io/base/progress.h"

namespace igev::synthetic {
namespace {

std::shared_ptr<const Texture> FlatTexture() {
  return std::make_shared<Texture>(cv::Mat(16, 16, CV_8UC3, cv::Scalar(128, 128, 128)), false, "procedural_flat");
}

SceneObject MakeObject(MeshData mesh, TextureMapping mapping) {
  SceneObject object;
  object.mesh = std::move(mesh);
  object.mapping = mapping;
  object.texture = FlatTexture();
  return object;
}

PinholeCamera Camera(const Eigen::Vector3d& eye, const Eigen::Vector3d& target, int width = 320, int height = 240) {
  PinholeCamera camera;
  camera.width = width;
  camera.height = height;
  camera.K = IntrinsicsFromFov(width, height, 60);
  camera.K(0, 2) += 3.3;  // an off-centre principal point, to catch convention slips
  camera.cam_from_world = LookAt(eye, target, Eigen::Vector3d::UnitZ());
  return camera;
}

TEST(Renderer, PlaneDepthIsExact) {
  Scene scene;
  scene.objects.push_back(MakeObject(MakePlane(40, 40), TextureMapping::kCube));  // z = 0
  const Renderer renderer(scene);
  const PinholeCamera camera = Camera({1.5, -4, 3}, {0, 0, 0});
  const cv::Mat depth = renderer.RenderDepth(camera);
  const Eigen::Matrix3d K_inv = camera.K.inverse();
  const Eigen::Matrix3d R_t = camera.R().transpose();
  const Eigen::Vector3d c = camera.Center();
  int checked = 0;
  double max_rel = 0;
  for (int row = 0; row < depth.rows; ++row) {
    for (int col = 0; col < depth.cols; ++col) {
      const Eigen::Vector3d d = R_t * (K_inv * Eigen::Vector3d(col, row, 1));  // camera z = 1
      if (d.z() >= 0) continue;                                               // ray misses the floor
      const double z = -c.z() / d.z();                                        // z-depth of the hit
      const Eigen::Vector3d hit = c + z * d;
      if (std::abs(hit.x()) > 19.9 || std::abs(hit.y()) > 19.9) continue;
      ASSERT_GT(depth.at<float>(row, col), 0) << row << "," << col;
      max_rel = std::max(max_rel, std::abs(depth.at<float>(row, col) - z) / z);
      ++checked;
    }
  }
  EXPECT_GT(checked, depth.rows * depth.cols / 2);
  EXPECT_LT(max_rel, 2e-6) << "float32 ray casting should be exact to rounding";
}

TEST(Renderer, SphereDepthWithinTessellationError) {
  constexpr int kSegments = 256;
  constexpr double kRadius = 1.0;
  Scene scene;
  scene.objects.push_back(MakeObject(MakeSphere(kRadius, kSegments), TextureMapping::kSpherical));
  const Renderer renderer(scene);
  const PinholeCamera camera = Camera({0.3, -4, 0.5}, {0, 0, 0});
  const cv::Mat depth = renderer.RenderDepth(camera);
  const Eigen::Matrix3d K_inv = camera.K.inverse();
  const Eigen::Matrix3d R_t = camera.R().transpose();
  const Eigen::Vector3d c = camera.Center();
  // The facets lie inside the sphere by at most 2 r (1 - cos(pi / segments)) along the normal.
  const double chord = 2 * kRadius * (1 - std::cos(M_PI / kSegments));
  int hits = 0, misses = 0;
  for (int row = 0; row < depth.rows; ++row) {
    for (int col = 0; col < depth.cols; ++col) {
      const Eigen::Vector3d d = R_t * (K_inv * Eigen::Vector3d(col, row, 1));
      // |c + z d|^2 = r^2
      const double a = d.squaredNorm(), b = 2 * c.dot(d), q = c.squaredNorm() - kRadius * kRadius;
      const double disc = b * b - 4 * a * q;
      const float rendered = depth.at<float>(row, col);
      if (disc <= 0) {
        EXPECT_EQ(rendered, 0.0f);  // background stays empty
        ++misses;
        continue;
      }
      const double z = (-b - std::sqrt(disc)) / (2 * a);
      const Eigen::Vector3d n = (c + z * d).normalized();
      const double cos_view = std::abs(n.dot(d.normalized()));
      if (cos_view < 0.3) continue;  // near the silhouette the facet error is amplified
      ASSERT_GT(rendered, 0);
      EXPECT_NEAR(rendered, z, chord / cos_view * 1.05 + 1e-5) << row << "," << col;
      ++hits;
    }
  }
  EXPECT_GT(hits, 2000);
  EXPECT_GT(misses, 2000);
}

TEST(Renderer, SupersampledTraceKeepsExactCentreDepth) {
  TextureBankOptions texture_options;
  texture_options.size = 64;
  TextureBank bank(texture_options);
  Rng rng(5);
  TabletopSceneOptions scene_options;
  scene_options.min_objects = scene_options.max_objects = 6;
  const Scene scene = GenerateTabletopScene(scene_options, bank, rng);
  const Renderer renderer(scene);
  const PinholeCamera camera = Camera({3, -3, 2.5}, {0, 0, 0.2}, 160, 120);
  RenderOptions options;
  options.supersample = 2;
  const GeometryBuffer g = renderer.Trace(camera, options);
  EXPECT_EQ(g.albedo.cols, 320);
  EXPECT_EQ(g.depth.cols, 160);
  const cv::Mat reference = renderer.RenderDepth(camera);
  EXPECT_EQ(cv::norm(g.depth, reference, cv::NORM_INF), 0.0);
  const cv::Mat radiance = renderer.Shade(g, RandomLighting(scene, false, rng), options);
  EXPECT_EQ(radiance.size(), cv::Size(160, 120));
  // Object ids agree with depth validity.
  EXPECT_EQ(cv::countNonZero(g.object_ids >= 0), cv::countNonZero(g.depth > 0));
}

// min_walls: the scan's floor gets that many backdrop walls, one per side, at the floor's edge.
TEST(TabletopScene, MinWallsPutAWallOnEverySide) {
  TextureBankOptions texture_options;
  texture_options.size = 64;
  TextureBank bank(texture_options);
  TabletopSceneOptions options;
  options.min_objects = options.max_objects = 5;
  options.min_walls = options.max_walls = 4;
  for (uint64_t seed = 0; seed < 4; ++seed) {
    Rng rng(seed);
    const Scene scene = GenerateTabletopScene(options, bank, rng);
    ASSERT_EQ(scene.objects.size(), 1u + 4u + 5u) << "floor, 4 walls, 5 objects";
    Eigen::Vector3f sum_of_normals = Eigen::Vector3f::Zero();
    for (int w = 1; w <= 4; ++w) {
      const SceneObject& wall = scene.objects[w];
      EXPECT_EQ(wall.shape, ShapeKind::kPlane);
      EXPECT_NEAR(wall.position.head<2>().norm(), 0.5f * options.floor_size, 1e-4f);
      // Its normal is horizontal and faces the centre of the floor.
      const Eigen::Vector3f normal = wall.world_from_object * Eigen::Vector3f::UnitZ();
      EXPECT_NEAR(normal.z(), 0.0f, 1e-5f);
      const Eigen::Vector3f inward = Eigen::Vector3f(-wall.position.x(), -wall.position.y(), 0).normalized();
      EXPECT_NEAR(normal.dot(inward), 1.0f, 1e-4f);
      sum_of_normals += normal;
    }
    EXPECT_LT(sum_of_normals.norm(), 1e-4f) << "the four walls face each other in pairs";
  }
  options.min_walls = 3;
  options.max_walls = 2;
  EXPECT_FALSE(options.Check());
}

// The extent a texture spans: the largest side of the object's bounding box.
float LargestExtent(const SceneObject& object) {
  Eigen::Vector3f lo = Eigen::Vector3f::Constant(1e30f), hi = -lo;
  for (const auto& v : object.mesh.vertices) {
    lo = lo.cwiseMin(v);
    hi = hi.cwiseMax(v);
  }
  return (hi - lo).maxCoeff();
}

// single_tile: no surface holds more than one tile of its texture, and the floor and walls carry
// patchworks of distinct patches; the default options draw exactly what they drew before.
TEST(TabletopScene, SingleTileSurfacesDoNotRepeatTheirTexture) {
  TextureBankOptions texture_options;
  texture_options.size = 32;
  TabletopSceneOptions options;
  options.min_objects = options.max_objects = 12;
  options.min_walls = options.max_walls = 2;
  options.single_tile = true;
  options.backdrop_patches = 4;
  const auto scene_of_seed = [&](uint64_t seed) {
    TextureBank bank(texture_options);  // the scene's textures are shared pointers and outlive the bank
    Rng rng(seed);
    return GenerateTabletopScene(options, bank, rng);
  };
  for (uint64_t seed = 0; seed < 3; ++seed) {
    const Scene scene = scene_of_seed(seed);
    ASSERT_EQ(scene.objects.size(), 1u + 2u + 12u);
    for (size_t i = 0; i < scene.objects.size(); ++i) {
      const SceneObject& object = scene.objects[i];
      const float size = static_cast<float>(object.texture->size());
      const float extent = LargestExtent(object);
      const bool loop = object.mapping == TextureMapping::kSpherical || object.mapping == TextureMapping::kCylindrical ||
                        object.mapping == TextureMapping::kToroidal;
      if (loop) {
        // One repeat around the loop (procedural textures wrap without a mirror).
        const float circumference = 2 * static_cast<float>(M_PI) *
                                    (object.mapping == TextureMapping::kToroidal ? object.major_radius : object.radius);
        EXPECT_NEAR(object.texels_per_unit.x() * circumference, size, 1e-3f * size) << "object " << i;
      } else {
        EXPECT_LE(object.texels_per_unit.maxCoeff() * extent, size * 1.0001f) << "object " << i << " repeats its tile";
      }
      // The floor a 4 x 4 patchwork, the two walls 2 x 2.
      if (i <= 2) {
        EXPECT_EQ(object.texture->name(), i == 0 ? "patchwork4" : "patchwork2") << "object " << i;
      }
    }
    // The floor's patches are different textures, not copies of one.
    const cv::Mat& floor = scene.objects[0].texture->level(0);
    ASSERT_EQ(floor.rows, 4 * 32);
    EXPECT_GT(cv::norm(floor(cv::Rect(0, 0, 32, 32)), floor(cv::Rect(32, 0, 32, 32)), cv::NORM_L1), 1.0);
  }
  // Without it (the training sets) tiles repeat: on some surface of every scene here.
  options.single_tile = false;
  options.backdrop_patches = 0;
  for (uint64_t seed = 0; seed < 3; ++seed) {
    const Scene scene = scene_of_seed(seed);
    EXPECT_NE(scene.objects[0].texture->name().rfind("patchwork", 0), 0u);
    bool repeats = false;
    for (const SceneObject& object : scene.objects) {
      repeats |= object.texels_per_unit.maxCoeff() * LargestExtent(object) > 1.5f * object.texture->size();
    }
    EXPECT_TRUE(repeats) << "seed " << seed;
  }
}

TEST(Renderer, RendersVgaViewWithShadows) {
  TextureBank bank(TextureBankOptions{});
  Rng rng(7);
  const Scene scene = GenerateTabletopScene(TabletopSceneOptions{}, bank, rng);
  const Renderer renderer(scene);
  const PinholeCamera camera = Camera({3, -3, 2.5}, {0, 0, 0.2}, 640, 480);
  const Lighting lighting = RandomLighting(scene, false, rng);
  renderer.Render(camera, lighting, RenderOptions{});  // warm-up
  Timer timer;
  const RenderedView view = renderer.Render(camera, lighting, RenderOptions{});
  const double seconds = timer.ElapsedSeconds();
  LOG_INFO << "640x480 view with shadows: " << seconds << " s (" << scene.num_triangles() << " triangles)";
  // The tabletop fills most of the view (its speed is logged above; no test bounds wall time).
  EXPECT_GT(cv::countNonZero(view.depth > 0), 640 * 480 / 3);
}

}  // namespace
}  // namespace igev::synthetic
