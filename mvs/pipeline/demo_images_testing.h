// Test helper of the COLMAP and whole-job tests: the synthetic demo scene's photos.
#pragma once

#include <string>

#include "io/base/file_util.h"
#include "synthetic/datasets.h"

namespace igev::mvs {

// The demo scene (16 views, 320x240: COLMAP registers them all) rendered into <dir>/scene; returns
// its images folder.
inline std::string RenderDemoImages(const std::string& dir) {
  synthetic::DemoSceneOptions scene;
  scene.output_dir = JoinPath(dir, "scene");
  scene.num_views = 16;
  scene.width = 320;
  scene.height = 240;
  synthetic::GenerateDemoScene(scene);
  return JoinPath(scene.output_dir, "images");
}

}  // namespace igev::mvs
