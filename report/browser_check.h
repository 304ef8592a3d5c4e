// Opening a report page in headless Chromium and judging what came back (test support for
// report/browser_test.cc; unit-tested on synthetic input in report/report_test.cc).
//
// One Chromium run gives three things: the DOM after the page's checks (--dump-dom: the status
// element #igev-status that report.js fills, see assets/report.js), the browser's log
// (--enable-logging=stderr: every console message of the page is a line with "CONSOLE"), and a
// screenshot (--screenshot). --virtual-time-budget lets the page finish its asynchronous checks
// (scripts loaded on request, image probes) before the DOM is dumped and the screenshot taken.
// WebGL runs on SwiftShader (--use-angle=swiftshader --enable-unsafe-swiftshader), so no GPU is
// needed; --disable-gpu keeps it from starting a GPU process, which WebGL on SwiftShader does not
// need (Chromium 156: the same pictures, a run 2-3 times faster); --no-sandbox because CI runs as
// root in a container.
#pragma once

#include <string>
#include <vector>

#include <opencv2/core.hpp>

namespace igev::report::testing {

// $IGEV_CHROMIUM if set, else the first of chromium, chromium-browser, google-chrome on PATH; "".
std::string FindChromium();

struct BrowserRun {
  int exit_code = -1;
  std::string dom;      // --dump-dom output
  std::string log;      // stderr
  cv::Mat screenshot;   // BGR, empty when Chromium wrote none
  double seconds = 0;   // wall time of the whole run, browser start included
};

// Opens `url` (file://...) at width x height CSS pixels, with a fresh profile under `work_dir`.
// `extra_flags` are added to the command line (e.g. "--disable-webgl").
BrowserRun RunHeadless(const std::string& chromium, const std::string& url, const std::string& work_dir, int width,
                       int height, const std::string& extra_flags = "", int virtual_time_ms = 20000);

struct PageStatus {
  bool found = false;        // #igev-status is in the DOM
  std::string status;        // "ok", "error", or "loading" when the checks never finished
  std::string text;          // the page's list of problems (one per line), unescaped
  double load_ms = -1;       // data-load-ms (virtual time under --virtual-time-budget)
  bool has_canvas = false;   // data-canvas present
  cv::Rect canvas;           // the viewer's canvas, CSS pixels of the page
};
PageStatus ParseStatus(const std::string& dom);

// The console messages in a Chromium log that are not the page's own "igev-report: ..." lines
// (an uncaught exception, a console.error of three.js, ...): each is a failure. The GL driver's
// performance notes ("GL Driver Message (OpenGL, Performance, ...): GPU stall due to ReadPixels",
// which SwiftShader logs when the screenshot reads the canvas back) are the browser's, not the page's.

std::vector<std::string> ForeignConsoleLines(const std::string& log);
// The page's own console lines ("igev-report: status ok after 120 ms").
std::vector<std::string> PageConsoleLines(const std::string& log);

// Whether the canvas region of a screenshot shows a picture: the region is cut into an 8 x 8 grid,
// a cell counts when more than 0.5% of its pixels differ from `background_bgr` by more than 24 in
// some channel; blank unless at least 6 cells, spread over at least 3 rows and 3 columns, count. A
// line of text over an empty canvas (e.g. "WebGL is not available") lights one row only, the
// page's error banner at most two.
struct CanvasJudgement {
  double fraction = 0;  // of all pixels in the region that differ from the background
  int cells = 0, rows = 0, columns = 0;
  bool blank = true;
};
CanvasJudgement JudgeCanvas(const cv::Mat& screenshot_bgr, const cv::Rect& region, const cv::Vec3b& background_bgr);

}  // namespace igev::report::testing
