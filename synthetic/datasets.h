// Writers of the synthetic data sets: MVS sets in the DTU training and test layouts, stereo sets in the
// Scene Flow layout, and the demo scene of the whole-pipeline run. Every scene depends only on
// (seed, scene index), so sets can be grown or resumed (`first_scene`, skip of finished scenes) and
// regenerated bit-identically by the same build.
//
// MVS training layout (IGEV-MVS dtu_yao.py, ../shared/docs/igev_reference.md section 6), scan N = "scan<N>":
//   Rectified/scanN_train/rect_{v+1:03d}_{l}_r5000.png  8-bit RGB, width x height, lights l = 0..num_lights-1
//   Cameras_1/scanN_train/{v:08d}_cam.txt  extrinsic (world-to-camera), K, "depth_min depth_max"
//   Cameras_1/scanN_train/pair.txt          this scan's view pairs (ground-truth MVSNet score)
//   Cameras_1/pair.txt                      shared by all scans (what dtu_yao.py reads); written by the
//                                           first scan generated, valid for all since every scan uses
//                                           the same rig layout (view order, rings) with small jitter
//   Depths_raw/scanN/depth_map_{v:04d}.pfm and depth_visual_{v:04d}.png (255 = valid)
//   scans.txt                               names of all finished scans (dtu_yao.py's list file)
// Intrinsics: cam files hold K * intrinsics_scale in rows 0-1. The default 0.25 is the authors'
// convention (their cams are for 160x128 and dtu_yao.py multiplies by 4 for 640x512 images); 1.0 writes
// the K of the written images. Depth: with authors_depth_layout (default) the maps are stored the way
// dtu_yao.py reads DTU's 1600x1200 Depths_raw: each image pixel (x, y) is the 2x2 block at
// (2 (x + 80), 2 (y + 44)) of a (2 W + 320) x (2 H + 176) map (zeros elsewhere), so their nearest
// half-size resize and centre crop to W x H gives back the image-aligned map exactly. Without it,
// Depths/ (the folder name is depth_folder) holds image-aligned maps.
//
// MVS test layout (dtu_yao_eval.py / custom.py; what our depth estimator reads), per scan folder scanN/:
//   images/{v:08d}.jpg, cams/{v:08d}_cam.txt (K of the image, full resolution), pair.txt,
//   plus ground truth: depth_gt/{v:08d}.pfm (image-aligned z-depth, 0 = none), gt_points.ply, gt_mesh.ply.
//
// Stereo layout (Scene Flow / FlyingThings3D, stereo_datasets.py), scene N = "A/{N:04d}":
//   frames_cleanpass/<split>/A/NNNN/{left,right}/{f:04d}.png  noise-free renders
//   frames_finalpass/<split>/A/NNNN/{left,right}/{f:04d}.png  with camera effects
//   disparity/<split>/A/NNNN/{left,right}/{f:04d}.pfm         positive disparity in pixels
//   camera_data/<split>/A/NNNN/camera_data.txt                per frame: "f fx fy cx cy baseline"
// The pair is rectified by construction (same K, right camera shifted by +baseline along x), so
// right(x - d, y) shows the same point as left(x, y). The baseline of each frame is chosen so its
// largest disparity is U(min_max_disparity, max_max_disparity).
//
// Pixel convention of all cam files: pixel centres at integer coordinates (see camera.h).
#pragma once

#include <cstdint>
#include <string>

#include "synthetic/camera.h"
#include "synthetic/camera_effects.h"
#include "synthetic/renderer.h"
#include "synthetic/scene.h"
#include "synthetic/texture.h"

namespace igev::synthetic {

enum class MvsLayout { kTrain, kTest };

struct MvsSetOptions {
  MvsSetOptions();

  std::string output_dir;
  MvsLayout layout = MvsLayout::kTrain;
  int num_scenes = 10;       // scans first_scene .. first_scene + num_scenes - 1
  int first_scene = 0;       // scan index i is written as "scan{i+1}"
  int num_views = 16;        // views per scan (>= 5: reference + 4 sources)
  int width = 640;           // dtu_yao.py trains at 640 x 512
  int height = 512;
  uint64_t seed = 0;
  int num_lights = 7;        // train layout: DTU's light indices 0..6, each a lighting + camera effects
  double intrinsics_scale = 0.25;  // train layout: K rows 0-1 scale in the cam files (see above)
  bool authors_depth_layout = true;
  std::string cameras_folder = "Cameras_1";
  std::string depth_folder = "Depths_raw";  // "Depths" is the usual name without authors_depth_layout
  double depth_margin = 0.05;  // cam files' range = [min (1 - m), max (1 + m)] of the view's GT depth
  int max_sources = 10;        // sources per view in pair.txt
  double min_fov_deg = 40;     // horizontal field of view per scan ~ U(min, max)
  double max_fov_deg = 60;
  bool overwrite = false;      // false: scans already finished are skipped
  TabletopSceneOptions scene;  // default scale 500: DTU-like millimetre depths (~400-1200)
  RingRigOptions rig;          // num_views is taken from above; radius is set per scan from the fov
  // Share of scans shot by a multi-baseline row of cameras (LinearRigOptions) instead of the ring:
  // the small, nearly parallel baselines of rectified sequences and hand-held photo rows, which a ring
  // never shows. Per such scan the step's disparity at the target is log-uniform in
  // [min_step_disparity, max_step_disparity] pixels, and with probability linear_jitter_probability
  // the row is hand-held (linear_jittered's jitters) instead of exactly rectified.
  double linear_rig_probability = 0;
  double min_step_disparity = 1.5;
  double max_step_disparity = 24;
  double linear_jitter_probability = 0.5;
  LinearRigOptions linear;           // num_views, distance and step_disparity are set per scan
  LinearRigOptions linear_jittered;  // the same with the hand-held jitters
  TextureBankOptions textures;
  CameraEffectsOptions effects;
  RenderOptions render;

  bool Check() const;
};

void GenerateMvsSet(const MvsSetOptions& options);

// Rectified multi-baseline sets in the layout igev_eval_mvs reads (io/multibaseline.h), one folder
// per scene: scene_NNN/im0.png .. im{N-1}.png (views equally spaced along +x, one camera, exactly
// rectified) and disp{r}.pfm, the exact disparity per view step of the middle view r = N / 2 (0 =
// background). The scenes are the MVS sets' (MvsSetOptions.scene and textures), seen from the front;
// the step is set per scene so that the reference's largest disparity (its 1st-percentile depth)
// is U(min_max_disparity, max_max_disparity) pixels a step: the synthetic twin of a real set with
// the same disparities per step (tsukuba: 5 to 14 px a step at 384x288).
struct MultiBaselineSetOptions {
  std::string output_dir;
  int num_scenes = 4;
  int first_scene = 0;
  int num_views = 5;
  int width = 384;
  int height = 288;
  uint64_t seed = 0;
  double min_max_disparity = 12;
  double max_max_disparity = 16;
  bool overwrite = false;
  MvsSetOptions mvs;   // scene content, textures, effects, rendering (its rig options are unused)

  bool Check() const;
};

void GenerateMultiBaselineSet(const MultiBaselineSetOptions& options);

struct StereoSetOptions {
  std::string output_dir;
  std::string split = "TRAIN";  // Scene Flow split folder (TRAIN / TEST)
  int num_scenes = 10;
  int first_scene = 0;
  int frames_per_scene = 5;     // camera poses per scene (small motions around a base pose)
  int width = 640;
  int height = 480;
  uint64_t seed = 0;
  double min_max_disparity = 60;   // each frame's largest disparity ~ U(min, max) pixels
  double max_max_disparity = 180;
  double min_fov_deg = 50;
  double max_fov_deg = 80;
  bool write_cleanpass = true;
  bool write_finalpass = true;
  bool write_right_disparity = true;
  bool overwrite = false;
  FlyingSceneOptions scene;
  TextureBankOptions textures;
  CameraEffectsOptions effects;
  RenderOptions render;

  bool Check() const;
};

void GenerateStereoSet(const StereoSetOptions& options);

// The demo scene: a ring of views around a richly textured object cluster on a textured floor, with
// its exact ground truth. Layout under output_dir:
//   images/{v:08d}.jpg        the input images (COLMAP image folder and DTU test layout at once)
//   cams/{v:08d}_cam.txt      ground-truth cameras (MVSNet format, K of the image), pair.txt
//   depth_gt/{v:08d}.pfm      exact z-depth (0 = background)
//   sparse_gt/                COLMAP text model with the true poses (PINHOLE, cx + 0.5 convention) and
//                             points3D = ground-truth surface samples with their true tracks
//   gt_points.ply             coloured ground-truth cloud (all views' depths, voxel-downsampled)
//   gt_mesh.ply               the scene's triangles
//   README.txt                this description
struct DemoSceneOptions {
  std::string output_dir;
  int num_views = 16;
  int width = 640;
  int height = 480;
  uint64_t seed = 1;
  std::string texture_dir;    // optional photographs (otherwise procedural textures only)
  bool camera_effects = true; // mild noise and JPEG q95; false = noise-free renders (PNG quality kept)
  int supersample = 1;        // anti-aliasing of the images (ground truth stays exact); 1 keeps it fast

  bool Check() const;
};

void GenerateDemoScene(const DemoSceneOptions& options);

}  // namespace igev::synthetic
