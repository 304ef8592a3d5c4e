// A small workspace in the layout of `igev_mvs run`, made from an analytic scene (a textured ball on
// a chequered floor, seen by a ring of cameras) so that every part of the report has real content
// without COLMAP or the networks: images, depth and confidence maps that agree with the fused cloud,
// a COLMAP model with tracks, the summaries and logs, a mesh, and an aligned/ folder with the
// alignment, the cloud evaluation and pred_error.ply. Used by the report's tests and for the README
// screenshot; also three small evaluation folders (stereo, DTU, multi-view) for the evaluation pages.
#pragma once

#include <string>

namespace igev::report::testing {

struct FixtureOptions {
  int num_views = 6;
  int width = 160, height = 120;
  int floor_points_per_axis = 140;  // fused cloud: this squared on the floor plus ~3/4 of it on the ball
};

// Writes the workspace into `workspace` and the aligned folder into `aligned`. The image names
// include one with a space ("view 03.jpg") and one in a subfolder ("sub/view_05.png"), which the
// page must encode and the thumbnails must flatten.
void WriteFixtureWorkspace(const std::string& workspace, const std::string& aligned,
                           const FixtureOptions& options = FixtureOptions());

// Evaluation folders as igev_eval_stereo, igev_eval_dtu and igev_eval_mvs write them (JSON + maps
// or error clouds; figures made up).
void WriteFixtureStereoEval(const std::string& dir);
void WriteFixtureDtuEval(const std::string& dir);
void WriteFixtureMvsEval(const std::string& dir);

}  // namespace igev::report::testing
