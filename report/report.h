// Report pages: one self-contained report.html per workspace (the whole job's result: a 3-D viewer of
// the fused cloud, mesh, sparse points and cameras, a per-view gallery and the run's figures) and one
// per evaluation folder (sortable tables with the error maps or error clouds beside each row).
//
//   igev::report::WorkspaceReportOptions options;
//   options.workspace = "out/demo/workspace";
//   options.aligned_dir = "out/demo/aligned";     // optional: alignment.json, cloud_eval.json, pred_error.ply
//   const igev::report::ReportResult r = igev::report::WriteWorkspaceReport(options);
//   // -> out/demo/workspace/report.html + out/demo/workspace/report/
//
// The page opens straight from the file system (file://, no server, no network). Chromium refuses
// fetch()/XMLHttpRequest of local files from a file:// page, so every piece of data the page needs
// is a JavaScript file loaded by a <script> tag: report/data.js (figures, cameras), report/cloud.js
// etc. (point clouds as base64, see cloud_pack.h), report/mesh.js (loaded on request). Images are
// <img> elements, which file:// pages may load: the gallery shows thumbnails written to
// report/thumbs/ and links the workspace's own images. three.js r111 (Debian's libjs-three:
// three.min.js, OrbitControls.js, PLYLoader.js) is copied into report/; without it the page still
// shows the figures and the gallery, and says that the 3-D view needs libjs-three.
//
// Size: the point clouds dominate. Each point costs 10 bytes (three 16-bit coordinates quantised to
// the cloud's bounding box, RGB, one confidence byte) before base64 (x 4/3), so the default budget of
// 2 M fused points is at most 26.7 MB; the whole report (report.html and report/) is bounded by
// MaxReportBytes(options, num_views): 80 MB at the defaults plus 50 kB per view, of which the mesh
// (37 MB at most, loaded only on request) is not loaded when the page opens.
//
// Every file is written atomically (io/base/file_util.h); report.html is written last, so a page
// under its final name always finds its scripts. A rerun replaces the earlier report and removes the
// files of report/ it no longer writes.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

namespace igev::report {

struct WorkspaceReportOptions {
  // COLMAP-layout workspace of `igev_mvs run`: sparse/, images/, fused.ply, previews/, ... (every
  // part is optional; what is missing is listed on the page).
  std::string workspace;
  // Folder of `igev_align` / `igev_eval_cloud` outputs (alignment.json, cloud_eval.json,
  // pred_error.ply); "" uses <workspace>/aligned when it exists.
  std::string aligned_dir;
  // Point budgets: clouds with more points are thinned by a voxel grid (one point per occupied
  // voxel, at the voxel's centroid and mean colour) to at most this many points.
  size_t max_cloud_points = 2000000;   // fused.ply
  size_t max_error_points = 1000000;   // pred_error.ply (the cloud coloured by its distance to the truth)
  size_t max_sparse_points = 200000;   // COLMAP's points3D
  // The mesh (meshed-poisson.ply) is embedded, for loading on request, up to this many triangles.
  size_t max_mesh_triangles = 1000000;
  // Per-point confidence of the fused cloud for its confidence colours: the mean confidence of the
  // depth maps that see the point within `confidence_depth_tolerance` (relative) of its depth.
  bool confidence_colors = true;
  double confidence_depth_tolerance = 0.01;
  // Longer side of the gallery thumbnails, pixels.
  int thumbnail_size = 192;
  // Folder of Debian's libjs-three; "" = $IGEV_THREE_JS_DIR, else /usr/share/javascript/three.
  std::string three_js_dir;

  bool Check() const;
};

struct ReportResult {
  std::string html_path;            // <folder>/report.html
  uint64_t total_bytes = 0;         // report.html + report/ (everything the report wrote)
  uint64_t startup_bytes = 0;       // what the page loads when opened (total without the mesh)
  uint64_t bound_bytes = 0;         // the stated bound on total_bytes for these options
  size_t cloud_points = 0;          // fused points shown (after thinning)
  size_t cloud_input_points = 0;    // fused points in fused.ply
  size_t num_views = 0;             // gallery entries
  bool has_viewer = false;          // three.js was found and copied
  std::vector<std::string> notes;   // what the page could not show, and why
};

// Writes <workspace>/report.html and <workspace>/report/. Throws DataError naming the file when an
// input exists but cannot be read (a damaged fused.ply, summary or model), igev::Error when the
// workspace folder does not exist; missing parts are notes, not errors.
ReportResult WriteWorkspaceReport(const WorkspaceReportOptions& options);

// The bound on ReportResult::total_bytes: budgets x bytes per point x 4/3, the mesh at its triangle
// budget, thumbnails of at most 16 KB (3 per view), the scripts and the HTML (2 KB per view + 256 KB).
uint64_t MaxReportBytes(const WorkspaceReportOptions& options, size_t num_views);

// Stage times of one `igev_mvs run` (name, wall seconds), kept in <workspace>/logs/run_times.json
// for the report. Stages are merged by name into an existing file, so a resumed run updates the
// stages it ran; each entry records the time of the latest run of that stage (a resumed stage that
// found its work done records the short time of that check).
void RecordRunTimes(const std::string& workspace, const std::vector<std::pair<std::string, double>>& stages);

struct EvalReportOptions {
  // Output folder of igev_eval_stereo (stereo_eval.json), igev_eval_dtu (dtu_eval.json) or
  // igev_eval_mvs (mvs_eval.json); report.html and report/ are written there.
  std::string dir;
  // DTU: each error cloud (vis_%03d_{d2s,s2d}.ply) is thinned to this many points for the viewer.
  size_t max_cloud_points = 300000;
  std::string three_js_dir;  // as for WorkspaceReportOptions
};

// Sortable tables of the evaluation in `dir`, with each row's error map (stereo, multi-view: the
// PNGs the evaluation wrote beside its tables) or error clouds (DTU: loaded into one 3-D viewer on
// a click). Throws DataError naming the JSON file when it is missing or malformed.
ReportResult WriteStereoEvalReport(const EvalReportOptions& options);
ReportResult WriteDtuEvalReport(const EvalReportOptions& options);
ReportResult WriteMvsEvalReport(const EvalReportOptions& options);

}  // namespace igev::report
