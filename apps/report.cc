// igev_report: writes (or rewrites) the report page of a workspace or of an evaluation folder, the
// same page that `igev_mvs run` / `igev_mvs report` and the evaluation commands write (report/report.h).
// Torch-free, so it builds in seconds.
//
//   igev_report workspace --workspace out/demo/workspace --aligned out/demo/aligned
//   igev_report stereo --dir eval_mb        # igev_eval_stereo --out eval_mb
//   igev_report dtu --dir eval_dtu          # igev_eval_dtu --out eval_dtu
//   igev_report mvs --dir eval_tsukuba      # igev_eval_mvs --out eval_tsukuba
//
// Prints the page's path and size. Exit status 1 on bad input (the message names the file).
#include <CLI/CLI.hpp>

#include <cstdlib>
#include <iostream>

#include "apps/app_util.h"
#include "io/base/check.h"
#include "report/html.h"
#include "report/report.h"
#include "report/report_flags.h"

int main(int argc, char** argv) {
  using namespace igev;
  CLI::App app{"Report page (report.html) of a reconstruction workspace or an evaluation folder"};
  app.require_subcommand(1);
  report::WorkspaceReportOptions ws;
  report::EvalReportOptions ev;

  CLI::App* workspace = app.add_subcommand("workspace", "Report of an `igev_mvs run` workspace");
  workspace->add_option("--workspace", ws.workspace, "Workspace (sparse/, images/, fused.ply, ...)")->required();
  report::AddWorkspaceReportFlags(workspace, &ws);
  workspace->add_option("--three-js", ws.three_js_dir,
                        "Folder of three.js r111 (default: $IGEV_THREE_JS_DIR or /usr/share/javascript/three)");

  std::vector<CLI::App*> evals;
  for (const auto& [name, what] : {std::pair<const char*, const char*>{"stereo", "igev_eval_stereo (stereo_eval.json)"},
                                   {"dtu", "igev_eval_dtu (dtu_eval.json, vis_*.ply)"},
                                   {"mvs", "igev_eval_mvs (mvs_eval.json)"}}) {
    CLI::App* cmd = app.add_subcommand(name, std::string("Report of an output folder of ") + what);
    cmd->add_option("--dir", ev.dir, "The evaluation's --out folder")->required();
    if (std::string(name) == "dtu") {
      cmd->add_option("--max-points", ev.max_cloud_points, "Points per error cloud in the viewer")
          ->check(CLI::PositiveNumber);
    }
    cmd->add_option("--three-js", ev.three_js_dir, "Folder of three.js r111 (as for workspace)");
    evals.push_back(cmd);
  }
  CLI11_PARSE(app, argc, argv);
  return apps::RunReportingErrors("igev_report", [&] {
    report::ReportResult r;
    if (workspace->parsed()) {
      r = report::WriteWorkspaceReport(ws);
    } else if (evals[0]->parsed()) {
      r = report::WriteStereoEvalReport(ev);
    } else if (evals[1]->parsed()) {
      r = report::WriteDtuEvalReport(ev);
    } else {
      r = report::WriteMvsEvalReport(ev);
    }
    std::cout << r.html_path << " (" << report::FormatBytes(r.total_bytes) << " with report/)" << std::endl;
    return EXIT_SUCCESS;
  });
}
