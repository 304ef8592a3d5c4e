// Random scenes for the synthetic data sets: textured primitive objects at random poses, floors,
// walls and rooms, and random lighting. Everything is drawn from an explicit Rng, so a seed fixes the
// scene (see random.h for what that guarantees).
//
// World frame: z up for table-top scenes. Lengths are in scene units; options.scale multiplies every
// length, e.g. scale 500 gives DTU-like millimetre numbers (objects ~100-250, depths ~400-1000).
#pragma once

#include <Eigen/Core>
#include <memory>
#include <string>
#include <vector>

#include "synthetic/random.h"
#include "synthetic/shapes.h"
#include "synthetic/texture.h"

namespace igev::synthetic {

enum class ShapeKind { kBox, kSphere, kCylinder, kTorus, kBlob, kPlane, kRoom };

// How a surface point (object frame) is turned into texture coordinates (in length units):
enum class TextureMapping {
  kCube,         // project along the dominant axis of the face normal (boxes, planes, rooms)
  kSpherical,    // longitude * r, colatitude * r
  kCylindrical,  // angle * r, z; caps planar
  kToroidal,     // major angle * R, tube angle * r
};

struct SceneObject {
  ShapeKind shape = ShapeKind::kBox;
  MeshData mesh;                                                  // object frame
  Eigen::Matrix3f world_from_object = Eigen::Matrix3f::Identity();  // rotation
  Eigen::Vector3f position = Eigen::Vector3f::Zero();             // object origin in the world
  TextureMapping mapping = TextureMapping::kCube;
  std::shared_ptr<const Texture> texture;
  // Texture density along the two texture axes: level-0 texels per length unit. For the wrapping
  // mappings (spherical, cylindrical, toroidal) it is quantised so a full turn holds a whole number of
  // texture repeats, which keeps tileable textures seamless.
  Eigen::Vector2f texels_per_unit = Eigen::Vector2f::Constant(256);
  float texture_angle = 0;                // rotation of the texture coordinates (radians)
  Eigen::Vector2f texture_offset = Eigen::Vector2f::Zero();  // texels
  Eigen::Vector3f tint = Eigen::Vector3f::Ones();            // albedo multiplier (linear RGB)
  float radius = 1;                       // r of the spherical / cylindrical mapping, tube r of a torus
  float major_radius = 0;                 // R of a torus (toroidal mapping)

  // Object-frame point / direction of a world point / direction.
  Eigen::Vector3f ToObject(const Eigen::Vector3f& world) const {
    return world_from_object.transpose() * (world - position);
  }
};

struct Light {
  bool directional = true;
  Eigen::Vector3f vector = Eigen::Vector3f::UnitZ();  // directional: unit vector towards the light;
                                                      // point: the light's position
  Eigen::Vector3f intensity = Eigen::Vector3f::Ones();  // linear RGB
  float falloff_distance = 0;  // point lights: intensity / (1 + (d / falloff_distance)^2); 0 = none
};

struct Lighting {
  Eigen::Vector3f ambient = Eigen::Vector3f::Constant(0.3f);
  std::vector<Light> lights;
  // A nominal exposure that maps a white surface facing the lights to about 0.8 (camera auto-exposure
  // done once per lighting, so all views of one lighting share it and stay photo-consistent).
  float NominalExposure() const;
};

struct Scene {
  std::vector<SceneObject> objects;
  Eigen::Vector3f focus = Eigen::Vector3f::Zero();  // centre of the object cluster
  float radius = 1;                                 // radius of the object cluster around focus

  size_t num_triangles() const;
};

// A random object of the given shape with a size drawn in [min_size, max_size] (largest extent),
// a random orientation, a texture from `bank` and a random texture density and tint.
// single_tile: as TabletopSceneOptions::single_tile.
SceneObject RandomObject(ShapeKind shape, float min_size, float max_size, TextureBank& bank, Rng& rng,
                         bool single_tile = false);

struct TabletopSceneOptions {
  int min_objects = 10;  // objects on and above the floor
  int max_objects = 24;
  float cluster_radius = 1.0f;           // objects are centred within this radius of the origin (xy)
  float min_object_size = 0.15f;         // largest extent of an object
  float max_object_size = 0.6f;
  double floating_probability = 0.25;    // share of objects hovering above the floor
  float floor_size = 5.0f;               // side of the square floor
  // min_walls..max_walls backdrop walls at the floor's edge (min_walls > 0: real photos have a
  // background everywhere, which scans open to the black sky never teach; 0 keeps older sets unchanged).
  int min_walls = 0;
  int max_walls = 2;
  float scale = 1.0f;                    // multiplies every length
  // Real surfaces do not repeat their pattern, and repeated tiles give SIFT false matches that pass
  // COLMAP's verification (the demo scene with tiles: 77 of its 120 view pairs verified on mostly
  // false matches, and 5 of 8 COLMAP runs misplaced cameras). With single_tile
  // no surface shows more than one tile of its texture: a tile spans 1 to 2.5 extents (a plane's
  // extent is its larger side) and closed loops hold the fewest repeats. The training sets keep tiles.
  bool single_tile = false;
  // Floor and walls: 0 = one texture draw; k > 0 = a k x k patchwork of independent textures on the
  // floor and (k+1)/2 squared on the walls, which are seen from further away (TextureBank::DrawPatchwork),
  // so that with single_tile one tile over the whole floor keeps its detail.
  int backdrop_patches = 0;

  bool Check() const;
};

// Objects on (and above) a textured floor, optionally with walls behind; focus is the cluster centre.
Scene GenerateTabletopScene(const TabletopSceneOptions& options, TextureBank& bank, Rng& rng);

struct FlyingSceneOptions {
  int min_objects = 25;  // objects floating in front of the camera
  int max_objects = 60;
  float min_depth = 1.5f;   // objects are placed at depths (along the view axis) in [min, max]
  float max_depth = 12.0f;
  float fov_degrees = 60;   // horizontal field of view they are spread over (plus a margin)
  float aspect = 4.0f / 3;  // height / width of that field is 1 / aspect
  float scale = 1.0f;
  // Large flat boards (0..max per scene) tilted up to 70 degrees away from the camera, at random depths:
  // the slanted planes of real scenes (Middlebury's tables, walls, Wood2's boards), which the small
  // objects and the far room walls alone do not teach. Drawn from their own random stream, so a set
  // rendered with 0 is unchanged.
  int max_slanted_planes = 0;

  bool Check() const;
};

// FlyingThings-style: a textured room around a camera at the origin looking along +y (z up), filled
// with objects spread over the camera's field of view at random depths. Every ray hits something.
Scene GenerateFlyingScene(const FlyingSceneOptions& options, TextureBank& bank, Rng& rng);

// 1-2 random lights: directional from the upper hemisphere for outdoor/table-top scenes, point lights
// inside the scene's extent otherwise; random ambient level and colour temperature.
Lighting RandomLighting(const Scene& scene, bool point_lights, Rng& rng);

}  // namespace igev::synthetic
