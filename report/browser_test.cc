// The report pages in a real browser: headless Chromium (Debian's chromium; WebGL on SwiftShader)
// opens the fixture workspace's report.html#selftest and the evaluation pages, and the test fails on
// any console message other than the page's own status line, on a status other than "ok" (the page
// lists every script or image that did not load, every exception and console.error/warn), on a
// gallery image that did not load, and on a blank WebGL canvas, judged from the screenshot's pixels.
// A damaged page (a missing thumbnail, a broken script, no WebGL) must fail each check.
//
// Without chromium the tests skip, unless IGEV_REQUIRE_SHARED=1 (CI), where they fail.
// IGEV_REPORT_SCREENSHOT=<file.png> also saves the screenshot of the workspace page there (the
// README's picture); IGEV_KEEP_TEST_DIRS=1 keeps the pages, DOM dumps and Chromium logs.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <iostream>

#include <opencv2/imgcodecs.hpp>

#include "io/base/file_util.h"
#include "report/browser_check.h"
#include "report/html.h"
#include "report/report.h"
#include "report/report_fixture.h"
#include "tests/testing.h"

namespace igev::report {
namespace {

namespace fs = std::filesystem;
using testing::BrowserRun;
using testing::PageStatus;
using testing::RunHeadless;

// The viewer's clear colour (report.js: 0x1d1f21) as BGR.
const cv::Vec3b kCanvasBackground(0x21, 0x1f, 0x1d);
constexpr int kWidth = 1280, kHeight = 900;

#define CHROMIUM_OR_SKIP(var)                                                                           \
  const std::string var = testing::FindChromium();                                                      \
  if (var.empty()) {                                                                                    \
    if (::igev::testing::SharedRequired()) FAIL() << "chromium not found (Debian package chromium, or IGEV_CHROMIUM)"; \
    GTEST_SKIP() << "chromium not found: install Debian's chromium (scripts/install_deps.sh) or set IGEV_CHROMIUM";     \
  }

std::string FileUrl(const std::string& path) { return "file://" + UrlPath(fs::absolute(path).lexically_normal().string()); }

std::string Describe(const BrowserRun& run, const PageStatus& s) {
  std::string out = "exit " + std::to_string(run.exit_code) + ", status '" + s.status + "': " + s.text;
  for (const std::string& l : testing::ForeignConsoleLines(run.log)) out += "\n  console: " + l;
  return out;
}

// The checks of a page that must load cleanly.
void ExpectClean(const BrowserRun& run, const PageStatus& s) {
  EXPECT_EQ(run.exit_code, 0) << run.log.substr(run.log.size() > 3000 ? run.log.size() - 3000 : 0);
  ASSERT_TRUE(s.found) << "no #igev-status in the DOM:\n" << run.dom.substr(0, 2000);
  EXPECT_EQ(s.status, "ok") << Describe(run, s);
  EXPECT_TRUE(s.text.empty()) << s.text;
  EXPECT_TRUE(testing::ForeignConsoleLines(run.log).empty()) << Describe(run, s);
  const auto own = testing::PageConsoleLines(run.log);
  ASSERT_EQ(own.size(), 1u) << Describe(run, s);
  EXPECT_NE(own[0].find("igev-report: status ok"), std::string::npos) << own[0];
  ASSERT_FALSE(run.screenshot.empty());
}

TEST(BrowserTest, WorkspaceReportLoadsCleanlyAndDrawsTheCloud) {
  CHROMIUM_OR_SKIP(chromium);
  const std::string dir = ::igev::testing::CreateTestDir("report_browser");
  const std::string ws = JoinPath(dir, "workspace");
  testing::WriteFixtureWorkspace(ws, JoinPath(dir, "aligned"));
  WorkspaceReportOptions options;
  options.workspace = ws;
  options.aligned_dir = JoinPath(dir, "aligned");
  const ReportResult report = WriteWorkspaceReport(options);
  ASSERT_TRUE(report.has_viewer) << "three.js (libjs-three) is needed for this test";

  const BrowserRun run = RunHeadless(chromium, FileUrl(report.html_path) + "#selftest", dir, kWidth, kHeight);
  const PageStatus s = testing::ParseStatus(run.dom);
  ExpectClean(run, s);
  ASSERT_TRUE(s.has_canvas) << Describe(run, s);
  EXPECT_GT(s.canvas.width, 400);
  EXPECT_GT(s.canvas.height, 300);
  const testing::CanvasJudgement canvas = testing::JudgeCanvas(run.screenshot, s.canvas, kCanvasBackground);
  EXPECT_FALSE(canvas.blank) << "WebGL canvas blank: " << canvas.cells << " cells in " << canvas.rows << " rows lit, "
                             << canvas.fraction * 100 << "% of the pixels";
  // Every gallery thumbnail is an <img> that loaded (the page checked each; count them here so that
  // a gallery without images cannot pass).
  size_t thumbs = 0;
  for (size_t pos = 0; (pos = run.dom.find("src=\"report/thumbs/", pos)) != std::string::npos; ++pos) ++thumbs;
  EXPECT_EQ(thumbs, 6u * 3);

  std::cout << "report page: " << FormatBytes(report.total_bytes) << " (" << report.total_bytes << " bytes; "
            << FormatBytes(report.startup_bytes) << " load when opened), bound " << FormatBytes(report.bound_bytes)
            << "; Chromium run " << run.seconds << " s (start, load, self-test, screenshot), page checks done at "
            << s.load_ms << " ms of page time; canvas " << canvas.fraction * 100 << "% drawn" << std::endl;
  RecordProperty("page_bytes", std::to_string(report.total_bytes));
  RecordProperty("chromium_seconds", std::to_string(run.seconds));

  if (const char* shot = std::getenv("IGEV_REPORT_SCREENSHOT"); shot != nullptr && *shot != '\0') {
    // The README's picture: the page as it opens (no self-test) with the first camera selected.
    const BrowserRun view = RunHeadless(chromium, FileUrl(report.html_path) + "#camera=0", dir, 1100, 760);
    ASSERT_FALSE(view.screenshot.empty());
    ASSERT_TRUE(cv::imwrite(shot, view.screenshot, {cv::IMWRITE_PNG_COMPRESSION, 9}));
    std::cout << "screenshot: " << shot << " (" << fs::file_size(shot) << " bytes)" << std::endl;
  }

  // The same page, damaged three ways, must fail each check: a thumbnail removed (a gallery image
  // that does not load), the sparse points' script broken (an uncaught exception), and WebGL off (a
  // blank canvas where the cloud was).
  const fs::path thumb = fs::path(ws) / "report/thumbs/s192/view_01_depth.jpg";
  ASSERT_TRUE(fs::remove(thumb));
  WriteFileAtomically(JoinPath(ws, "report/sparse.js"), [](std::ostream& out) { out << "IGEV_BLOBS[ = ;\n"; });
  const BrowserRun bad = RunHeadless(chromium, FileUrl(report.html_path) + "#selftest", dir, kWidth, kHeight,
                                     "--disable-webgl --disable-3d-apis");
  const PageStatus bs = testing::ParseStatus(bad.dom);
  ASSERT_TRUE(bs.found) << bad.dom.substr(0, 2000);
  EXPECT_EQ(bs.status, "error");
  EXPECT_NE(bs.text.find("image did not load: report/thumbs/s192/view_01_depth.jpg"), std::string::npos) << bs.text;
  EXPECT_NE(bs.text.find("Script error in one of the report/ scripts"), std::string::npos) << bs.text;
  EXPECT_NE(bs.text.find("WebGL"), std::string::npos) << bs.text;
  bool uncaught = false;
  for (const std::string& l : testing::ForeignConsoleLines(bad.log)) uncaught |= l.find("Uncaught SyntaxError") != std::string::npos;
  EXPECT_TRUE(uncaught) << "the broken script's exception should be on the console";
  ASSERT_FALSE(bad.screenshot.empty());
  EXPECT_TRUE(testing::JudgeCanvas(bad.screenshot, s.canvas, kCanvasBackground).blank)
      << "no WebGL, yet the canvas region is judged drawn";
}

TEST(BrowserTest, EvaluationPagesLoadCleanly) {
  CHROMIUM_OR_SKIP(chromium);
  const std::string dir = ::igev::testing::CreateTestDir("report_browser_eval");
  EvalReportOptions o;
  // DTU: the error clouds load into the viewer on request; the self-test loads each.
  o.dir = JoinPath(dir, "dtu");
  testing::WriteFixtureDtuEval(o.dir);
  const ReportResult dtu = WriteDtuEvalReport(o);
  const BrowserRun run = RunHeadless(chromium, FileUrl(dtu.html_path) + "#selftest", dir, kWidth, kHeight);
  const PageStatus s = testing::ParseStatus(run.dom);
  ExpectClean(run, s);
  ASSERT_TRUE(s.has_canvas);
  EXPECT_FALSE(testing::JudgeCanvas(run.screenshot, s.canvas, kCanvasBackground).blank);

  // Stereo: lazy error maps, which the self-test loads and checks.
  o.dir = JoinPath(dir, "stereo");
  testing::WriteFixtureStereoEval(o.dir);
  const ReportResult stereo = WriteStereoEvalReport(o);
  fs::remove(JoinPath(o.dir, "igev/Motorcycle_error.png"));  // linked, then gone: must be reported
  const BrowserRun srun = RunHeadless(chromium, FileUrl(stereo.html_path) + "#selftest", dir, kWidth, kHeight);
  const PageStatus ss = testing::ParseStatus(srun.dom);
  ASSERT_TRUE(ss.found) << srun.dom.substr(0, 2000);
  EXPECT_EQ(ss.status, "error");
  EXPECT_NE(ss.text.find("igev/Motorcycle_error.png"), std::string::npos) << ss.text;
  EXPECT_EQ(ss.text.find("sgbm/"), std::string::npos) << "only the removed map is missing: " << ss.text;
}

}  // namespace
}  // namespace igev::report
