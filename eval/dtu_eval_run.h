// Multi-scan DTU evaluation: finds each scan's prediction and ground truth, scores it with
// EvaluateDtuPoints, keeps going when a scan fails (it is reported as failed), and writes the
// per-scan and mean table as markdown, CSV and JSON plus the port's error-coloured clouds.
//
// Output files in `out_dir`:
//   dtu_eval.md, dtu_eval.csv, dtu_eval.json   per-scan figures and the mean over the scored scans
//   vis_%03d_d2s.ply   the thinned prediction, coloured by its distance to the STL points
//   vis_%03d_s2d.ply   the STL points, coloured by their distance to the in-box prediction
// (colours: DtuErrorColor; the file names are the port's vis_{scan:03}_d2s.ply / _s2d.ply).
#pragma once

#include <string>
#include <vector>

#include "eval/dtu_eval.h"

namespace igev::eval {

// The 22 DTU test scans (IGEV-MVS lists/dtu/test.txt, BaseEvalMain_web.m UsedSets).
std::vector<int> DtuTestScans();

struct DtuEvalRunOptions {
  // Folder with Points/stl/stl%03d_total.ply and ObsMask/{ObsMask%d_10,Plane%d}.mat. Required.
  std::string gt_dir;
  // One prediction file; then `scans` must hold exactly one scan. Exclusive with pred_dir.
  std::string pred_file;
  // Folder of predictions, one per scan, named by `pattern` or else `<method>%03d_l3.ply`.
  std::string pred_dir;
  // Lower-case method name of the DTU naming <method>%03d_l3.ply (e.g. "igev" -> igev001_l3.ply).
  std::string method;
  // printf-style file name relative to pred_dir with one integer conversion for the scan id, e.g.
  // "scan%d/fused.ply" or "mvsnet%03d_l3.ply" ("%%" is a literal %). Takes precedence over method.
  std::string pattern;
  // Scans to evaluate (default: the 22 test scans).
  std::vector<int> scans = DtuTestScans();
  // Where the tables and error clouds go; empty writes nothing.
  std::string out_dir;
  // Write vis_%03d_d2s.ply / vis_%03d_s2d.ply per scan (needs out_dir).
  bool write_error_clouds = true;
  // Score scans without ObsMask/Plane%d.mat with P = (0, 0, 0, 1) instead of failing them.
  bool allow_missing_plane = false;
  DtuEvalOptions eval;

  bool Check() const;
};

// The prediction file of `scan` under the options' naming.
std::string DtuPredictionPath(const DtuEvalRunOptions& options, int scan);
// Formats a printf-style pattern with exactly one integer conversion (%d, %3d, %03d...); throws
// igev::Error for any other conversion or count.
std::string FormatScanPattern(const std::string& pattern, int scan);

struct DtuScanReport {
  int scan = 0;
  std::string prediction;  // path of the prediction file
  bool ok = false;
  std::string error;       // why the scan failed (when !ok)
  DtuScanMetrics metrics;  // valid when ok
  double seconds = 0;      // wall time of the scan
};

struct DtuEvalReport {
  std::vector<DtuScanReport> scans;
  // Means over the scans that were scored (NaN when none was).
  int num_ok = 0;
  int num_failed = 0;
  double accuracy = 0;
  double completeness = 0;
  double overall = 0;
  double accuracy_median = 0;
  double completeness_median = 0;
};

// Evaluates every scan of the options; a scan whose files are missing or broken is recorded as
// failed and the run continues. Writes the outputs when out_dir is set.
DtuEvalReport RunDtuEval(const DtuEvalRunOptions& options);

// Averages the scored scans into the report's mean fields.
void ComputeDtuMeans(DtuEvalReport* report);

// Renderings of the report.
std::string DtuReportMarkdown(const DtuEvalReport& report);
std::string DtuReportCsv(const DtuEvalReport& report);
std::string DtuReportJson(const DtuEvalReport& report, const DtuEvalRunOptions& options);
// Writes dtu_eval.md/.csv/.json into out_dir atomically.
void WriteDtuReport(const std::string& out_dir, const DtuEvalReport& report, const DtuEvalRunOptions& options);
// Writes vis_%03d_d2s.ply and vis_%03d_s2d.ply into out_dir atomically.
void WriteDtuErrorClouds(const std::string& out_dir, int scan, const DtuEvalDetails& details,
                         const DtuGroundTruth& gt, const DtuEvalOptions& options);

}  // namespace igev::eval
