// igev_synth: renders synthetic data sets with exact ground truth (synthetic/datasets.h).
//
//   igev_synth --kind demo --out demo                         # the whole-pipeline demo scene (seconds)
//   igev_synth --kind mvs --out synth_mvs --num-scenes 50      # DTU training layout (Rectified/, Cameras_1/, ...)
//   igev_synth --kind mvs-test --out synth_mvs_test --num-scenes 5   # DTU test layout (scanN/images, cams, pair.txt)
//   igev_synth --kind stereo --out synth_stereo --num-scenes 100     # Scene Flow layout
//   igev_synth --kind multibaseline --out synth_rows --num-scenes 4  # rectified rows for igev_eval_mvs
//   ... --texture-dir /usr/share/backgrounds                   # mix photographs into the texture bank
// A finished scene is skipped on a rerun (so an interrupted run resumes) unless --overwrite is given.
#include <CLI/CLI.hpp>
#include <algorithm>
#include <cstdlib>
#include <iostream>

#include "apps/app_util.h"
#include "synthetic/datasets.h"

int main(int argc, char** argv) {
  using namespace igev::synthetic;
  std::string kind = "demo";
  std::string output_dir;
  int num_scenes = 10, first_scene = 0, views = 0, frames = 5, width = 0, height = 0, lights = 7;
  int supersample = 0, slanted_planes = 0, min_walls = 0;
  uint64_t seed = 0;
  bool seed_given = false;
  std::string texture_dir, split = "TRAIN";
  double photo_probability = 0.5, intrinsics_scale = 0.25, min_disp = 60, max_disp = 180;
  bool plain_depth = false, no_effects = false, overwrite = false, no_shadows = false;

  CLI::App app{"Render synthetic MVS / stereo data sets and the demo scene with exact ground truth"};
  app.add_option("--kind", kind,
                 "demo | mvs (DTU training layout) | mvs-test (DTU test layout) | stereo (Scene Flow) | "
                 "multibaseline (rectified rows of views with the middle view's disparity, for igev_eval_mvs)")
      ->check(CLI::IsMember({"demo", "mvs", "mvs-test", "stereo", "multibaseline"}));
  app.add_option("--out", output_dir, "output folder")->required();
  app.add_option("--num-scenes", num_scenes, "scans (mvs) or scenes (stereo) to render")->check(CLI::PositiveNumber);
  app.add_option("--first-scene", first_scene, "index of the first scene (grow a set: each scene depends only on "
                                               "seed and index)")->check(CLI::NonNegativeNumber);
  app.add_option("--views", views, "views per scan (mvs: default 16) or of the demo (default 16)");
  app.add_option("--frames", frames, "stereo: frames (camera poses) per scene")->check(CLI::PositiveNumber);
  app.add_option("--width", width, "image width (default: mvs 640, stereo 640, demo 640)");
  app.add_option("--height", height, "image height (default: mvs 512, stereo 480, demo 480)");
  app.add_option("--seed", seed, "random seed (default: 0; demo: 1)")->each([&](const std::string&) {
    seed_given = true;
  });
  app.add_option("--texture-dir", texture_dir, "folder of photographs (searched recursively) mixed into the "
                                               "procedural texture bank");
  app.add_option("--photo-probability", photo_probability, "share of photo textures when --texture-dir is given")
      ->check(CLI::Range(0.0, 1.0));
  app.add_option("--min-walls", min_walls,
                 "mvs: at least this many backdrop walls (0-4, default 0) around each scan's floor, "
                 "so that views see a background instead of the black sky")
      ->check(CLI::Range(0, 4));
  double linear_rigs = 0;
  std::vector<double> step_disparity;
  app.add_option("--linear-rigs", linear_rigs,
                 "mvs: share of scans shot by a row of cameras (multi-baseline: small, parallel baselines) "
                 "instead of the ring; half of them hand-held (default 0)")
      ->check(CLI::Range(0.0, 1.0));
  app.add_option("--step-disparity", step_disparity,
                 "mvs: MIN MAX disparity a step of those rows at the target, log-uniform (default 1.5 24); "
                 "multibaseline: MIN MAX largest disparity a step of the middle view (default 12 16)")
      ->expected(2);
  app.add_option("--lights", lights, "mvs: lighting conditions per view (DTU: 7, files rect_*_{0..6}_r5000.png)");
  app.add_option("--intrinsics-scale", intrinsics_scale,
                 "mvs: K rows 0-1 in the cam files = K of the image x this (0.25 = the authors' DTU training cams, "
                 "which dtu_yao.py multiplies by 4; 1 = full resolution)");
  app.add_flag("--plain-depth-layout", plain_depth,
               "mvs: write image-aligned depth maps to Depths/ instead of the authors' Depths_raw 2x layout");
  app.add_option("--split", split, "stereo: Scene Flow split folder (TRAIN or TEST)");
  app.add_option("--min-max-disparity", min_disp, "stereo: lower bound of each frame's largest disparity (px)");
  app.add_option("--max-max-disparity", max_disp, "stereo: upper bound of each frame's largest disparity (px)");
  app.add_option("--slanted-planes", slanted_planes,
                 "stereo: up to this many large boards per scene, tilted up to 70 degrees (default 0)")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--supersample", supersample, "anti-aliasing rays per pixel and axis, 1-4 (default 2)")
      ->check(CLI::Range(0, 4));
  app.add_flag("--no-effects", no_effects, "no camera effects (noise, blur, JPEG, exposure/gamma jitter)");
  app.add_flag("--no-shadows", no_shadows, "do not cast shadow rays");
  app.add_flag("--overwrite", overwrite, "re-render scenes that are already finished");
  CLI11_PARSE(app, argc, argv);

  return igev::apps::RunReportingErrors("igev_synth", [&] {
    if (kind == "demo") {
      DemoSceneOptions options;
      options.output_dir = output_dir;
      if (views > 0) options.num_views = views;
      if (width > 0) options.width = width;
      if (height > 0) options.height = height;
      if (seed_given) options.seed = seed;
      if (supersample > 0) options.supersample = supersample;
      options.texture_dir = texture_dir;
      options.camera_effects = !no_effects;
      GenerateDemoScene(options);
      std::cout << "Demo scene written to " << output_dir << " (images in " << output_dir
                << "/images, ground truth beside them; see README.txt)\n";
    } else if (kind == "multibaseline") {
      MultiBaselineSetOptions options;
      options.output_dir = output_dir;
      options.num_scenes = num_scenes;
      options.first_scene = first_scene;
      if (views > 0) options.num_views = views;
      if (width > 0) options.width = width;
      if (height > 0) options.height = height;
      options.seed = seed;
      if (step_disparity.size() == 2) {
        options.min_max_disparity = step_disparity[0];
        options.max_max_disparity = step_disparity[1];
      }
      options.mvs.scene.min_walls = min_walls;
      options.mvs.scene.max_walls = std::max(options.mvs.scene.max_walls, min_walls);
      if (supersample > 0) options.mvs.render.supersample = supersample;
      options.mvs.render.shadows = !no_shadows;
      options.mvs.textures.texture_dir = texture_dir;
      options.mvs.textures.photo_probability = photo_probability;
      if (no_effects) options.mvs.effects = CameraEffectsOptions::None();
      options.overwrite = overwrite;
      GenerateMultiBaselineSet(options);
      std::cout << "Multi-baseline sets written to " << output_dir << "\n";
    } else if (kind == "mvs" || kind == "mvs-test") {
      MvsSetOptions options;
      options.output_dir = output_dir;
      options.layout = kind == "mvs" ? MvsLayout::kTrain : MvsLayout::kTest;
      options.num_scenes = num_scenes;
      options.first_scene = first_scene;
      if (views > 0) options.num_views = views;
      if (width > 0) options.width = width;
      if (height > 0) options.height = height;
      options.seed = seed;
      options.num_lights = lights;
      options.scene.min_walls = min_walls;
      options.scene.max_walls = std::max(options.scene.max_walls, min_walls);
      options.intrinsics_scale = intrinsics_scale;
      options.linear_rig_probability = linear_rigs;
      if (step_disparity.size() == 2) {
        options.min_step_disparity = step_disparity[0];
        options.max_step_disparity = step_disparity[1];
      }
      if (plain_depth) {
        options.authors_depth_layout = false;
        options.depth_folder = "Depths";
      }
      if (supersample > 0) options.render.supersample = supersample;
      options.render.shadows = !no_shadows;
      options.textures.texture_dir = texture_dir;
      options.textures.photo_probability = photo_probability;
      if (no_effects) options.effects = CameraEffectsOptions::None();
      options.overwrite = overwrite;
      GenerateMvsSet(options);
      std::cout << "MVS set written to " << output_dir << "\n";
    } else {
      StereoSetOptions options;
      options.output_dir = output_dir;
      options.split = split;
      options.num_scenes = num_scenes;
      options.first_scene = first_scene;
      options.frames_per_scene = frames;
      if (width > 0) options.width = width;
      if (height > 0) options.height = height;
      options.seed = seed;
      options.min_max_disparity = min_disp;
      options.max_max_disparity = max_disp;
      options.scene.max_slanted_planes = slanted_planes;
      options.render.supersample = supersample > 0 ? supersample : 2;
      options.render.shadows = !no_shadows;
      options.textures.texture_dir = texture_dir;
      options.textures.photo_probability = photo_probability;
      if (no_effects) options.effects = CameraEffectsOptions::None();
      options.overwrite = overwrite;
      GenerateStereoSet(options);
      std::cout << "Stereo set written to " << output_dir << "\n";
    }
    return EXIT_SUCCESS;
  });
}
