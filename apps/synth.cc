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
#include <string>
#include <vector>

#include "apps/app_util.h"
#include "synthetic/datasets.h"

namespace {

using namespace igev::synthetic;

// The command line, for every --kind (each uses the flags its help names).
struct SynthFlags {
  std::string kind = "demo";
  std::string output_dir;
  int num_scenes = 10, first_scene = 0, views = 0, frames = 5, width = 0, height = 0, lights = 7;
  int supersample = 0, slanted_planes = 0, min_walls = 0;
  uint64_t seed = 0;
  bool seed_given = false;
  std::string texture_dir, split = "TRAIN";
  double photo_probability = 0.5, intrinsics_scale = 0.25, min_disp = 60, max_disp = 180;
  bool plain_depth = false, no_effects = false, overwrite = false, no_shadows = false;
  double linear_rigs = 0;
  std::vector<double> step_disparity;
};

void AddFlags(CLI::App* app, SynthFlags* f) {
  app->add_option("--kind", f->kind,
                 "demo | mvs (DTU training layout) | mvs-test (DTU test layout) | stereo (Scene Flow) | "
                 "multibaseline (rectified rows of views with the middle view's disparity, for igev_eval_mvs)")
      ->check(CLI::IsMember({"demo", "mvs", "mvs-test", "stereo", "multibaseline"}));
  app->add_option("--out", f->output_dir, "output folder")->required();
  app->add_option("--num-scenes", f->num_scenes, "scans (mvs) or scenes (stereo) to render")->check(CLI::PositiveNumber);
  app->add_option("--first-scene", f->first_scene, "index of the first scene (grow a set: each scene depends only on "
                                               "seed and index)")->check(CLI::NonNegativeNumber);
  app->add_option("--views", f->views, "views per scan (mvs: default 16) or of the demo (default 16)");
  app->add_option("--frames", f->frames, "stereo: frames (camera poses) per scene")->check(CLI::PositiveNumber);
  app->add_option("--width", f->width, "image width (default: mvs 640, stereo 640, demo 640)");
  app->add_option("--height", f->height, "image height (default: mvs 512, stereo 480, demo 480)");
  app->add_option("--seed", f->seed, "random seed (default: 0; demo: 1)")->each([&](const std::string&) {
    f->seed_given = true;
  });
  app->add_option("--texture-dir", f->texture_dir, "folder of photographs (searched recursively) mixed into the "
                                               "procedural texture bank");
  app->add_option("--photo-probability", f->photo_probability, "share of photo textures when --texture-dir is given")
      ->check(CLI::Range(0.0, 1.0));
  app->add_option("--min-walls", f->min_walls,
                 "mvs: at least this many backdrop walls (0-4, default 0) around each scan's floor, "
                 "so that views see a background instead of the black sky")
      ->check(CLI::Range(0, 4));
  app->add_option("--linear-rigs", f->linear_rigs,
                 "mvs: share of scans shot by a row of cameras (multi-baseline: small, parallel baselines) "
                 "instead of the ring; half of them hand-held (default 0)")
      ->check(CLI::Range(0.0, 1.0));
  app->add_option("--step-disparity", f->step_disparity,
                 "mvs: MIN MAX disparity a step of those rows at the target, log-uniform (default 1.5 24); "
                 "multibaseline: MIN MAX largest disparity a step of the middle view (default 12 16)")
      ->expected(2);
  app->add_option("--lights", f->lights, "mvs: lighting conditions per view (DTU: 7, files rect_*_{0..6}_r5000.png)");
  app->add_option("--intrinsics-scale", f->intrinsics_scale,
                 "mvs: K rows 0-1 in the cam files = K of the image x this (0.25 = the authors' DTU training cams, "
                 "which dtu_yao.py multiplies by 4; 1 = full resolution)");
  app->add_flag("--plain-depth-layout", f->plain_depth,
               "mvs: write image-aligned depth maps to Depths/ instead of the authors' Depths_raw 2x layout");
  app->add_option("--split", f->split, "stereo: Scene Flow split folder (TRAIN or TEST)");
  app->add_option("--min-max-disparity", f->min_disp, "stereo: lower bound of each frame's largest disparity (px)");
  app->add_option("--max-max-disparity", f->max_disp, "stereo: upper bound of each frame's largest disparity (px)");
  app->add_option("--slanted-planes", f->slanted_planes,
                 "stereo: up to this many large boards per scene, tilted up to 70 degrees (default 0)")
      ->check(CLI::NonNegativeNumber);
  app->add_option("--supersample", f->supersample, "anti-aliasing rays per pixel and axis, 1-4 (default 2)")
      ->check(CLI::Range(0, 4));
  app->add_flag("--no-effects", f->no_effects, "no camera effects (noise, blur, JPEG, exposure/gamma jitter)");
  app->add_flag("--no-shadows", f->no_shadows, "do not cast shadow rays");
  app->add_flag("--overwrite", f->overwrite, "re-render scenes that are already finished");
}

// The set's size, seed and output flags (a set of scenes: mvs, mvs-test, multibaseline, stereo).
template <class SetOptions>
void ApplySetFlags(const SynthFlags& f, SetOptions* o) {
  o->output_dir = f.output_dir;
  o->num_scenes = f.num_scenes;
  o->first_scene = f.first_scene;
  if (f.width > 0) o->width = f.width;
  if (f.height > 0) o->height = f.height;
  o->seed = f.seed;
  o->overwrite = f.overwrite;
}

// The renderer, texture and camera-effect flags the data sets share.
template <class SetOptions>
void ApplyRenderingFlags(const SynthFlags& f, SetOptions* o) {
  if (f.supersample > 0) o->render.supersample = f.supersample;
  o->render.shadows = !f.no_shadows;
  o->textures.texture_dir = f.texture_dir;
  o->textures.photo_probability = f.photo_probability;
  if (f.no_effects) o->effects = CameraEffectsOptions::None();
}

void RenderDemo(const SynthFlags& f) {
  DemoSceneOptions options;
  options.output_dir = f.output_dir;
  if (f.views > 0) options.num_views = f.views;
  if (f.width > 0) options.width = f.width;
  if (f.height > 0) options.height = f.height;
  if (f.seed_given) options.seed = f.seed;
  if (f.supersample > 0) options.supersample = f.supersample;
  options.texture_dir = f.texture_dir;
  options.camera_effects = !f.no_effects;
  GenerateDemoScene(options);
  std::cout << "Demo scene written to " << f.output_dir << " (images in " << f.output_dir
            << "/images, ground truth beside them; see README.txt)\n";
}

void RenderMultiBaseline(const SynthFlags& f) {
  MultiBaselineSetOptions options;
  ApplySetFlags(f, &options);
  if (f.views > 0) options.num_views = f.views;
  if (f.step_disparity.size() == 2) {
    options.min_max_disparity = f.step_disparity[0];
    options.max_max_disparity = f.step_disparity[1];
  }
  options.mvs.scene.min_walls = f.min_walls;
  options.mvs.scene.max_walls = std::max(options.mvs.scene.max_walls, f.min_walls);
  ApplyRenderingFlags(f, &options.mvs);
  GenerateMultiBaselineSet(options);
  std::cout << "Multi-baseline sets written to " << f.output_dir << "\n";
}

void RenderMvs(const SynthFlags& f) {
  MvsSetOptions options;
  ApplySetFlags(f, &options);
  options.layout = f.kind == "mvs" ? MvsLayout::kTrain : MvsLayout::kTest;
  if (f.views > 0) options.num_views = f.views;
  options.num_lights = f.lights;
  options.scene.min_walls = f.min_walls;
  options.scene.max_walls = std::max(options.scene.max_walls, f.min_walls);
  options.intrinsics_scale = f.intrinsics_scale;
  options.linear_rig_probability = f.linear_rigs;
  if (f.step_disparity.size() == 2) {
    options.min_step_disparity = f.step_disparity[0];
    options.max_step_disparity = f.step_disparity[1];
  }
  if (f.plain_depth) {
    options.authors_depth_layout = false;
    options.depth_folder = "Depths";
  }
  ApplyRenderingFlags(f, &options);
  GenerateMvsSet(options);
  std::cout << "MVS set written to " << f.output_dir << "\n";
}

void RenderStereo(const SynthFlags& f) {
  StereoSetOptions options;
  ApplySetFlags(f, &options);
  options.split = f.split;
  options.frames_per_scene = f.frames;
  options.min_max_disparity = f.min_disp;
  options.max_max_disparity = f.max_disp;
  options.scene.max_slanted_planes = f.slanted_planes;
  options.render.supersample = 2;  // unless --supersample
  ApplyRenderingFlags(f, &options);
  GenerateStereoSet(options);
  std::cout << "Stereo set written to " << f.output_dir << "\n";
}

}  // namespace

int main(int argc, char** argv) {
  SynthFlags flags;
  CLI::App app{"Render synthetic MVS / stereo data sets and the demo scene with exact ground truth"};
  AddFlags(&app, &flags);
  CLI11_PARSE(app, argc, argv);
  return igev::apps::RunReportingErrors("igev_synth", [&] {
    if (flags.kind == "demo") {
      RenderDemo(flags);
    } else if (flags.kind == "multibaseline") {
      RenderMultiBaseline(flags);
    } else if (flags.kind == "mvs" || flags.kind == "mvs-test") {
      RenderMvs(flags);
    } else {
      RenderStereo(flags);
    }
    return EXIT_SUCCESS;
  });
}
