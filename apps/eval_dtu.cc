// igev_eval_dtu: scores point clouds (or meshes) against the DTU MVS benchmark with the public
// Python port's protocol (DTUeval-python), deterministic by default. Prints the per-scan and mean
// table (markdown) and writes dtu_eval.{md,csv,json} plus the error clouds to --out.
//
//   igev_eval_dtu --gt-dir /data/dtu_eval --pred-dir outputs --method igev --out eval_out
//   igev_eval_dtu --gt-dir /data/dtu_eval --pred outputs/igev001_l3.ply --scans 1
//   igev_eval_dtu --gt-dir /data/dtu_eval --pred-dir outputs --pattern "scan%d/fused.ply" --scans 1,4,9
//
// Exit codes: 0 all scans scored, 2 some scan failed (reported in the tables), 1 an error stopped
// the run (bad arguments, unwritable output).
#include <CLI/CLI.hpp>
#include <cstdlib>
#include <iostream>

#include "apps/app_util.h"
#include "eval/dtu_eval_run.h"
#include "io/base/check.h"
#include "io/base/logging.h"
#include "report/report.h"

int main(int argc, char** argv) {
  igev::eval::DtuEvalRunOptions options;
  std::string mode = igev::eval::DtuEvalModeName(options.eval.mode);
  bool no_clouds = false;

  CLI::App app{"DTU point-cloud evaluation (accuracy, completeness, overall), DTUeval-python protocol"};
  app.add_option("--gt-dir", options.gt_dir, "DTU evaluation folder with Points/stl/ and ObsMask/")->required();
  auto* pred = app.add_option("--pred", options.pred_file, "one prediction file (PLY); needs one --scans id");
  auto* pred_dir = app.add_option("--pred-dir", options.pred_dir, "folder of predictions, one per scan");
  pred->excludes(pred_dir);
  pred_dir->excludes(pred);
  app.add_option("--method", options.method, "method name of the file naming <method>%03d_l3.ply");
  app.add_option("--pattern", options.pattern,
                 "printf-style file name under --pred-dir with one %d for the scan (e.g. scan%d/fused.ply)");
  auto* scans = app.add_option("--scans", options.scans, "scan ids, comma-separated (default: the 22 test scans)")
                    ->delimiter(',');
  app.add_option("--out", options.out_dir, "output folder for dtu_eval.{md,csv,json} and vis_*.ply");
  app.add_flag("--no-error-clouds", no_clouds, "do not write the vis_%03d_{d2s,s2d}.ply clouds");
  app.add_flag("--allow-missing-plane", options.allow_missing_plane,
               "score scans without Plane%d.mat with P = (0,0,0,1) (every STL point counts)");
  app.add_option("--downsample", options.eval.downsample_density,
                 "radius of the greedy thinning and mesh sampling step, mm (default 0.2)");
  app.add_option("--patch", options.eval.patch_size, "margin around the bounding box, mm (default 60)");
  app.add_option("--max-dist", options.eval.max_dist, "distances >= this are dropped, mm (default 20)");
  app.add_option("--vis-threshold", options.eval.visualize_threshold,
                 "distance at which the error colours saturate, mm (default 10)");
  app.add_option("--mode", mode, "pcd (point cloud) or mesh (triangles sampled as the port does)")
      ->check(CLI::IsMember({"pcd", "mesh"}));
  app.add_option("--shuffle-seed", options.eval.shuffle_seed,
                 "shuffle the prediction with this seed before thinning (default: keep input order)");
  app.add_option("--threads", options.eval.num_threads, "worker threads (default 2)");
  CLI11_PARSE(app, argc, argv);
  return igev::apps::RunReportingErrors("igev_eval_dtu", [&] {
    // Flag-level twins of RunDtuEval's checks, so that the message names the flags.
    if (pred->empty() == pred_dir->empty()) {
      throw igev::Error("give either --pred (one file) or --pred-dir (one file per scan)");
    }
    if (!pred->empty() && scans->empty()) {
      throw igev::Error("--pred scores one scan: give its id with --scans (e.g. --scans 1)");
    }
    options.eval.mode = igev::eval::ParseDtuEvalMode(mode);
    options.write_error_clouds = !no_clouds;
    const igev::eval::DtuEvalReport report = igev::eval::RunDtuEval(options);
    std::cout << igev::eval::DtuReportMarkdown(report);
    if (!options.out_dir.empty()) {
      // report.html beside the tables (sortable, with the error clouds); a view of them, so a failure warns.
      try {
        igev::report::EvalReportOptions page;
        page.dir = options.out_dir;
        igev::report::WriteDtuEvalReport(page);
      } catch (const igev::Error& e) {
        LOG_WARNING << "no report.html: " << e.what();
      }
    }
    if (report.num_failed > 0) {
      LOG_ERROR << report.num_failed << " of " << report.scans.size() << " scans failed (see the table)";
      return 2;
    }
    return EXIT_SUCCESS;
  });
}
