// The parts of a workspace report (report.h) between reading the workspace and writing the page:
// workspace_report.cc reads the inputs and writes the 3-D scene's files, workspace_page.cc renders
// report.html from them. Internal to igev_report.
#pragma once

#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "io/colmap_model.h"
#include "report/report.h"

namespace igev::report::internal {

// What the workspace holds; each summary is json() when its file is absent.
struct WorkspaceInputs {
  std::string workspace;
  io::SparseModel model;
  bool has_model = false;
  std::string model_dir;              // sparse/ or sparse/0
  nlohmann::json depth_summary;       // depth_summary.json
  nlohmann::json fusion_summary;      // fusion_summary.json
  nlohmann::json run_times;           // logs/run_times.json
  nlohmann::json model_choice;        // logs/colmap_models.json
  std::string aligned_dir;            // "" when there is no alignment
  nlohmann::json alignment;           // <aligned>/alignment.json
  nlohmann::json cloud_eval;          // <aligned>/cloud_eval.json
};

// One gallery entry: a registered image and/or a view of depth_summary.json.
struct WorkspaceView {
  std::string name;
  const io::Image* image = nullptr;  // in the model, when registered
  nlohmann::json depth;              // its depth_summary.json entry (or null)
  nlohmann::json fusion;             // its fusion_summary.json entry (or null)
  int camera = -1;                   // index into the viewer's cameras
  // Thumbnails (relative to the workspace; "" when missing).
  std::string image_thumb, depth_thumb, confidence_thumb;
};

// The viewer's content, as data.js describes it.
struct WorkspaceScene {
  nlohmann::json scene = nlohmann::json::object();   // data.js' scene
  nlohmann::json clouds = nlohmann::json::object();  // name -> packed-cloud metadata
  std::vector<nlohmann::json> cameras;
  std::vector<std::string> scripts;                  // the page's <script> files, in load order
  bool has_confidence = false, has_error = false;
  nlohmann::json mesh;                                // metadata of report/mesh.js, or null
};

// report.html's body: the header, notes, viewer controls, the run's tables and the gallery.
std::string WorkspacePageBody(const WorkspaceReportOptions& options, const WorkspaceInputs& in,
                              const std::vector<WorkspaceView>& views, const WorkspaceScene& scene,
                              const ReportResult& result);

// 100 x fraction with `decimals`, and "%"; "-" when not finite.
std::string Percent(double fraction, int decimals = 1);
// The local time as "YYYY-MM-DD HH:MM".
std::string NowText();

}  // namespace igev::report::internal
