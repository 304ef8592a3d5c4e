// The report pages without a browser: thinning and packing of clouds, HTML helpers, the workspace
// page on the analytic fixture (what it embeds, what it states, its size bound, reruns, missing and
// damaged inputs) and the evaluation pages. report/browser_test.cc opens the same pages in Chromium.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <random>

#include <nlohmann/json.hpp>

#include "io/base/check.h"
#include "io/base/file_util.h"
#include "io/point_cloud.h"
#include "report/browser_check.h"
#include "report/cloud_pack.h"
#include "report/html.h"
#include "report/report.h"
#include "report/report_fixture.h"
#include "tests/testing.h"

namespace igev::report {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

// data.js is "window.IGEV_REPORT = {...};".
json ReadDataJs(const std::string& dir) {
  std::string text = ReadFileText(JoinPath(dir, "report/data.js"));
  const std::string prefix = "window.IGEV_REPORT = ";
  EXPECT_EQ(text.rfind(prefix, 0), 0u);
  text = text.substr(prefix.size());
  while (!text.empty() && (text.back() == '\n' || text.back() == ';')) text.pop_back();
  return json::parse(text);
}

// A blob script is `(window.IGEV_BLOBS = window.IGEV_BLOBS || {})["name"] = "<base64>";`.
std::vector<uint8_t> ReadBlob(const std::string& path, const std::string& name) {
  const std::string text = ReadFileText(path);
  const std::string key = "[\"" + name + "\"] = \"";
  const size_t at = text.find(key);
  EXPECT_NE(at, std::string::npos) << path;
  const size_t begin = at + key.size(), end = text.find('"', begin);
  return Base64Decode(text.substr(begin, end - begin));
}

size_t Count(const std::string& text, const std::string& what) {
  size_t n = 0;
  for (size_t pos = 0; (pos = text.find(what, pos)) != std::string::npos; pos += what.size()) ++n;
  return n;
}

TEST(CloudPack, Base64MatchesKnownVectorsAndRoundTrips) {
  const auto enc = [](const std::string& s) { return Base64Encode(reinterpret_cast<const uint8_t*>(s.data()), s.size()); };
  EXPECT_EQ(enc(""), "");
  EXPECT_EQ(enc("M"), "TQ==");
  EXPECT_EQ(enc("Ma"), "TWE=");
  EXPECT_EQ(enc("Man"), "TWFu");
  EXPECT_EQ(enc("any carnal pleasure."), "YW55IGNhcm5hbCBwbGVhc3VyZS4=");
  std::mt19937 rng(3);
  for (size_t n = 0; n < 40; ++n) {
    std::vector<uint8_t> bytes(n);
    for (auto& b : bytes) b = static_cast<uint8_t>(rng());
    EXPECT_EQ(Base64Decode(Base64Encode(bytes.data(), bytes.size())), bytes) << n;
  }
  EXPECT_THROW(Base64Decode("TQ="), Error);
  EXPECT_THROW(Base64Decode("T*=="), Error);
}

TEST(CloudPack, WithinTheBudgetTheCloudIsKept) {
  const std::vector<Eigen::Vector3f> points = {{0, 0, 0}, {1, 2, 3}, {-1, 0.5f, 2}};
  const ReportCloud c = ThinToBudget(points, {}, {0.5f, NAN, 1.0f}, 3);
  ASSERT_EQ(c.size(), 3u);
  EXPECT_EQ(c.points[1], points[1]);
  EXPECT_EQ(c.colors[0], (std::array<uint8_t, 3>{200, 200, 200}));  // grey without colours
  EXPECT_EQ(c.voxel_size, 0.0);
  EXPECT_TRUE(std::isnan(c.scalars[1]));
}

TEST(CloudPack, ThinningMeetsTheBudgetAndAveragesEachVoxel) {
  // A plane of 200 x 200 points (the surface law the size search assumes) and a tight cluster.
  std::vector<Eigen::Vector3f> points;
  std::vector<std::array<uint8_t, 3>> colors;
  std::vector<float> scalars;
  for (int y = 0; y < 200; ++y) {
    for (int x = 0; x < 200; ++x) {
      points.push_back(Eigen::Vector3f(x * 0.01f, y * 0.01f, 0));
      colors.push_back({static_cast<uint8_t>(x), static_cast<uint8_t>(y), 7});
      scalars.push_back((x + y) % 2 ? 0.2f : NAN);
    }
  }
  for (size_t budget : {1000u, 5000u, 20000u}) {
    const ReportCloud c = ThinToBudget(points, colors, scalars, budget);
    EXPECT_LE(c.size(), budget);
    EXPECT_GE(c.size(), budget / 2) << "the size search should use most of the budget";
    EXPECT_GT(c.voxel_size, 0.0);
    EXPECT_EQ(c.input_points, points.size());
    for (size_t i = 0; i < c.size(); ++i) {
      EXPECT_EQ(c.colors[i][2], 7);
      // Each voxel averages valid scalars only (all 0.2) and the plane stays a plane.
      EXPECT_TRUE(std::isnan(c.scalars[i]) || std::abs(c.scalars[i] - 0.2f) < 1e-6f);
      EXPECT_NEAR(c.points[i].z(), 0.0f, 1e-7f);
    }
  }
  // Two points in one voxel merge into their centroid and mean colour.
  std::vector<Eigen::Vector3f> pair = {{0, 0, 0}, {0.001f, 0, 0}, {10, 10, 10}};
  const ReportCloud merged = ThinToBudget(pair, {{0, 0, 0}, {100, 50, 10}, {1, 1, 1}}, {}, 2);
  ASSERT_EQ(merged.size(), 2u);
  EXPECT_NEAR(merged.points[0].x(), 0.0005f, 1e-6f);
  EXPECT_EQ(merged.colors[0], (std::array<uint8_t, 3>{50, 25, 5}));
}

TEST(CloudPack, PackedCloudsDecodeToTheQuantisedPoints) {
  ReportCloud c;
  std::mt19937 rng(1);
  std::uniform_real_distribution<float> u(-5, 5);
  for (int i = 0; i < 500; ++i) {
    c.points.push_back(Eigen::Vector3f(u(rng), u(rng) * 0.1f, 3));  // a flat axis: z
    c.colors.push_back({static_cast<uint8_t>(i), 2, 3});
    c.scalars.push_back(i % 5 == 0 ? NAN : (i % 100) / 99.0f);
  }
  json meta;
  const std::vector<uint8_t> bytes = PackCloud(c, &meta);
  EXPECT_EQ(bytes.size(), 500u * 10);
  EXPECT_EQ(meta["count"], 500);
  EXPECT_EQ(meta["step"][2].get<double>(), 0.0);
  const ReportCloud d = UnpackCloud(bytes, meta);
  ASSERT_EQ(d.size(), c.size());
  for (size_t i = 0; i < c.size(); ++i) {
    for (int a = 0; a < 3; ++a) {
      EXPECT_LE(std::abs(d.points[i][a] - c.points[i][a]), meta["step"][a].get<double>() * 0.5 + 1e-5) << i;
    }
    EXPECT_EQ(d.colors[i], c.colors[i]);
    if (std::isnan(c.scalars[i])) {
      EXPECT_TRUE(std::isnan(d.scalars[i]));
    } else {
      EXPECT_NEAR(d.scalars[i], c.scalars[i], 0.5 / 254 + 1e-6);
    }
  }
  c.scalars.clear();
  EXPECT_EQ(PackCloud(c, &meta).size(), 500u * 9);
}

TEST(Html, EscapesTextAndEncodesPaths) {
  EXPECT_EQ(HtmlEscape("a<b & \"c\" 'd'>"), "a&lt;b &amp; &quot;c&quot; &#39;d&#39;&gt;");
  EXPECT_EQ(UrlPath("images/view 03.jpg"), "images/view%2003.jpg");
  EXPECT_EQ(UrlPath("a#b%c?d/é"), "a%23b%25c%3Fd/%C3%A9");
  EXPECT_EQ(FormatCount(1234567), "1 234 567");
  EXPECT_EQ(FormatBytes(26700000), "26.7 MB");
  EXPECT_EQ(FormatSeconds(125), "2 min 05 s");
  EXPECT_EQ(Fixed(NAN, 2), "-");
  HtmlTable t({"a", "b"});
  t.Row("data-x=\"1\"").Cell("x<y").Number(2.5, 1, "%");
  const std::string html = t.Render();
  EXPECT_NE(html.find("<tr data-x=\"1\">"), std::string::npos);
  EXPECT_NE(html.find("data-sort=\"x&lt;y\">x&lt;y</td>"), std::string::npos);
  EXPECT_NE(html.find("class=\"num\" data-sort=\"2.5\">2.5%</td>"), std::string::npos);
}

TEST(BrowserCheck, JudgesCanvasPixels) {
  const cv::Vec3b bg(33, 31, 29);
  cv::Mat shot(400, 600, CV_8UC3, cv::Scalar(bg[0], bg[1], bg[2]));
  const cv::Rect canvas(50, 40, 480, 320);
  EXPECT_TRUE(testing::JudgeCanvas(shot, canvas, bg).blank);
  // A line of text at the top of an empty canvas is still blank.
  shot(cv::Rect(60, 50, 400, 12)).setTo(cv::Scalar(220, 220, 220));
  const testing::CanvasJudgement text = testing::JudgeCanvas(shot, canvas, bg);
  EXPECT_TRUE(text.blank);
  EXPECT_EQ(text.rows, 1);
  // Scattered points over the canvas are a picture.
  std::mt19937 rng(5);
  for (int i = 0; i < 3000; ++i) {
    shot.at<cv::Vec3b>(canvas.y + rng() % canvas.height, canvas.x + rng() % canvas.width) = cv::Vec3b(0, 160, 255);
  }
  const testing::CanvasJudgement points = testing::JudgeCanvas(shot, canvas, bg);
  EXPECT_FALSE(points.blank);
  EXPECT_GE(points.cells, 60);
  // Outside the region nothing counts.
  cv::Mat other(400, 600, CV_8UC3, cv::Scalar(bg[0], bg[1], bg[2]));
  other(cv::Rect(0, 0, 40, 400)).setTo(cv::Scalar(255, 255, 255));
  EXPECT_TRUE(testing::JudgeCanvas(other, canvas, bg).blank);
}

TEST(BrowserCheck, ParsesStatusAndConsoleLines) {
  const std::string dom =
      "<body><div id=\"igev-status\" data-status=\"error\" hidden=\"\" data-load-ms=\"321\" data-canvas=\"18,120,944,520\">"
      "image did not load: a&amp;b.jpg\nconsole.error: x &lt; y</div></body>";
  const testing::PageStatus s = testing::ParseStatus(dom);
  ASSERT_TRUE(s.found);
  EXPECT_EQ(s.status, "error");
  EXPECT_EQ(s.load_ms, 321);
  ASSERT_TRUE(s.has_canvas);
  EXPECT_EQ(s.canvas, cv::Rect(18, 120, 944, 520));
  EXPECT_EQ(s.text, "image did not load: a&b.jpg\nconsole.error: x < y");
  EXPECT_FALSE(testing::ParseStatus("<body></body>").found);
  const std::string log =
      "[1:1:1221/133406.886610:ERROR:dbus/object_proxy.cc:572] Failed to call method\n"
      "[1:1:1221/133408.540959:INFO:CONSOLE:5] \"igev-report: status ok after 88 ms\", source: file:///r/report.js (5)\n"
      "[1:1:1221/133408.548009:INFO:CONSOLE:9] \"Uncaught ReferenceError: x is not defined\", source: file:///r.html (9)\n";
  EXPECT_EQ(testing::PageConsoleLines(log).size(), 1u);
  ASSERT_EQ(testing::ForeignConsoleLines(log).size(), 1u);
  EXPECT_NE(testing::ForeignConsoleLines(log)[0].find("Uncaught ReferenceError"), std::string::npos);
}

class WorkspaceReportTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = ::igev::testing::CreateTestDir("report_workspace");
    ws_ = JoinPath(dir_, "workspace");
    aligned_ = JoinPath(dir_, "aligned");
    testing::WriteFixtureWorkspace(ws_, aligned_);
    options_.workspace = ws_;
    options_.aligned_dir = aligned_;
  }
  std::string dir_, ws_, aligned_;
  WorkspaceReportOptions options_;
};

TEST_F(WorkspaceReportTest, EmbedsEveryPartAndStatesTheFigures) {
  const ReportResult r = WriteWorkspaceReport(options_);
  const io::PointCloud fused = io::ReadPointCloudPly(JoinPath(ws_, "fused.ply"));
  EXPECT_EQ(r.html_path, JoinPath(ws_, "report.html"));
  EXPECT_EQ(r.cloud_input_points, fused.size());
  EXPECT_EQ(r.cloud_points, fused.size());  // within the default budget
  EXPECT_EQ(r.num_views, 6u);
  EXPECT_TRUE(r.has_viewer) << "install libjs-three";
  for (const char* f : {"report/three.min.js", "report/OrbitControls.js", "report/PLYLoader.js", "report/report.js",
                        "report/report.css", "report/data.js", "report/cloud.js", "report/error.js", "report/sparse.js",
                        "report/mesh.js"}) {
    EXPECT_TRUE(FileExists(JoinPath(ws_, f))) << f;
  }
  EXPECT_GT(r.total_bytes, r.startup_bytes);  // the mesh loads on request
  EXPECT_EQ(r.total_bytes - r.startup_bytes, fs::file_size(JoinPath(ws_, "report/mesh.js")));
  EXPECT_LE(r.total_bytes, r.bound_bytes);
  EXPECT_EQ(r.bound_bytes, MaxReportBytes(options_, 6));
  EXPECT_TRUE(r.notes.empty()) << r.notes.front();

  // The scene: six cameras with frusta and their images, three clouds.
  const json data = ReadDataJs(ws_);
  EXPECT_EQ(data["kind"], "workspace");
  const json& scene = data["scene"];
  ASSERT_EQ(scene["cameras"].size(), 6u);
  std::set<std::string> images;
  for (const json& c : scene["cameras"]) {
    EXPECT_EQ(c["corners"].size(), 4u);
    images.insert(c["image"].get<std::string>());
  }
  EXPECT_TRUE(images.count("images/view%2003.jpg"));
  EXPECT_TRUE(images.count("images/sub/view_05.png"));
  EXPECT_EQ(scene["clouds"]["fused"]["count"], fused.size());
  EXPECT_TRUE(scene["clouds"]["fused"]["has_scalar"].get<bool>());
  EXPECT_EQ(scene["mesh"]["triangles"], 12 * 24 * 2 + 2);
  // The scene's up is the world's +z of the fixture (cameras upright).
  EXPECT_GT(scene["up"][2].get<double>(), 0.95);

  // The packed fused cloud decodes to fused.ply (quantised), and its confidence is the maps': the
  // visible ball is seen with high confidence, the floor under the ball by no view.
  const ReportCloud cloud = UnpackCloud(ReadBlob(JoinPath(ws_, "report/cloud.js"), "fused"), scene["clouds"]["fused"]);
  ASSERT_EQ(cloud.size(), fused.size());
  size_t hidden = 0, confident = 0;
  for (size_t i = 0; i < cloud.size(); ++i) {
    ASSERT_LT((cloud.points[i] - fused.points[i]).norm(), 1e-3f) << i;
    const Eigen::Vector3f& p = fused.points[i];
    if (p.z() < -0.999f && p.head<2>().norm() < 0.5f) hidden += std::isnan(cloud.scalars[i]);
    if (p.z() > 0.5f) confident += cloud.scalars[i] > 0.4f;
  }
  EXPECT_GT(hidden, 100u);
  EXPECT_GT(confident, 100u);
  // The error cloud comes back into the workspace frame: its point k is fused point 2k.
  const ReportCloud error = UnpackCloud(ReadBlob(JoinPath(ws_, "report/error.js"), "error"), scene["clouds"]["error"]);
  ASSERT_GT(error.size(), 10u);
  for (size_t k = 0; k < error.size(); k += 97) EXPECT_LT((error.points[k] - fused.points[2 * k]).norm(), 2e-3f) << k;

  // The figures.
  const std::string html = ReadFileText(r.html_path);
  EXPECT_NE(html.find("images registered</th><td>6</td>"), std::string::npos);
  EXPECT_NE(html.find("COLMAP feature_extractor"), std::string::npos);
  EXPECT_NE(html.find("3.1 s"), std::string::npos);  // 0.052 minutes in its log
  EXPECT_NE(html.find("Poisson mesh"), std::string::npos);
  EXPECT_NE(html.find("92.40%"), std::string::npos);  // F-score at 0.05
  EXPECT_NE(html.find("30.000 deg"), std::string::npos);  // the alignment's rotation
  EXPECT_NE(html.find("skipped (exists)"), std::string::npos);
  EXPECT_EQ(Count(html, "class=\"view-card\""), 6u);
  EXPECT_NE(html.find("report/thumbs/s192/view%2003_image.jpg"), std::string::npos);
  EXPECT_TRUE(FileExists(JoinPath(ws_, "report/thumbs/s192/sub_view_05_confidence.jpg")));
  EXPECT_NE(html.find("Page size: "), std::string::npos);
  EXPECT_NE(html.find("<script src=\"report/cloud.js\"></script>"), std::string::npos);
  EXPECT_EQ(html.find("report/mesh.js\"></script>"), std::string::npos);  // not loaded when opened
}

TEST_F(WorkspaceReportTest, BudgetsThinAndRerunsRemoveWhatIsNoLongerWritten) {
  WriteWorkspaceReport(options_);
  ASSERT_TRUE(FileExists(JoinPath(ws_, "report/mesh.js")));
  WorkspaceReportOptions small = options_;
  small.max_cloud_points = 3000;
  small.max_mesh_triangles = 100;
  small.thumbnail_size = 64;
  const ReportResult r = WriteWorkspaceReport(small);
  EXPECT_LE(r.cloud_points, 3000u);
  EXPECT_GE(r.cloud_points, 1500u);
  EXPECT_FALSE(FileExists(JoinPath(ws_, "report/mesh.js")));
  EXPECT_FALSE(FileExists(JoinPath(ws_, "report/thumbs/s192/view_00_image.jpg")));
  EXPECT_TRUE(FileExists(JoinPath(ws_, "report/thumbs/s64/view_00_image.jpg")));
  ASSERT_FALSE(r.notes.empty());
  EXPECT_NE(r.notes[0].find("mesh not embedded"), std::string::npos);
  const std::string html = ReadFileText(r.html_path);
  EXPECT_NE(html.find(FormatCount(r.cloud_points) + " of " + FormatCount(r.cloud_input_points) + " points shown"),
            std::string::npos);
  EXPECT_EQ(r.total_bytes, r.startup_bytes);
}

TEST_F(WorkspaceReportTest, MissingPartsAreNotesAndDamagedOnesNameTheFile) {
  // Without three.js the page keeps its figures and says why there is no 3-D view.
  WorkspaceReportOptions no_three = options_;
  no_three.three_js_dir = JoinPath(dir_, "no-three");
  const ReportResult r = WriteWorkspaceReport(no_three);
  EXPECT_FALSE(r.has_viewer);
  EXPECT_FALSE(FileExists(JoinPath(ws_, "report/three.min.js")));
  EXPECT_NE(ReadFileText(r.html_path).find("libjs-three"), std::string::npos);

  // An empty workspace still gets a page.
  const std::string empty = JoinPath(dir_, "empty");
  CreateDirs(empty);
  WorkspaceReportOptions e;
  e.workspace = empty;
  const ReportResult er = WriteWorkspaceReport(e);
  EXPECT_TRUE(FileExists(er.html_path));
  EXPECT_GE(er.notes.size(), 2u);
  EXPECT_EQ(er.num_views, 0u);

  e.workspace = JoinPath(dir_, "does-not-exist");
  EXPECT_THROW(WriteWorkspaceReport(e), Error);

  // A damaged fused.ply is a DataError naming it.
  WriteFileAtomically(JoinPath(ws_, "fused.ply"), [](std::ostream& out) { out << "ply\nformat binary_little_endian 1.0\n"; });
  try {
    WriteWorkspaceReport(options_);
    ADD_FAILURE() << "no error for a damaged fused.ply";
  } catch (const DataError& err) {
    EXPECT_NE(std::string(err.what()).find("fused.ply"), std::string::npos) << err.what();
  }

  // A report/ folder some other tool made is not overwritten (nor cleaned).
  const std::string foreign = JoinPath(dir_, "foreign");
  CreateDirs(JoinPath(foreign, "report"));
  WriteFileAtomically(JoinPath(foreign, "report/notes.txt"), [](std::ostream& out) { out << "mine\n"; });
  e.workspace = foreign;
  EXPECT_THROW(WriteWorkspaceReport(e), Error);
  EXPECT_TRUE(FileExists(JoinPath(foreign, "report/notes.txt")));
}

TEST(RunTimes, StagesAreMergedByName) {
  const std::string ws = ::igev::testing::CreateTestDir("report_times");
  RecordRunTimes(ws, {{"COLMAP", 10}, {"depth", 20}});
  RecordRunTimes(ws, {{"depth", 2.5}, {"mesh", 4}});
  const json j = json::parse(ReadFileText(JoinPath(ws, "logs/run_times.json")));
  ASSERT_EQ(j["stages"].size(), 3u);
  EXPECT_EQ(j["stages"][0]["name"], "COLMAP");
  EXPECT_EQ(j["stages"][0]["seconds"], 10.0);
  EXPECT_EQ(j["stages"][1]["seconds"], 2.5);
  EXPECT_EQ(j["stages"][2]["name"], "mesh");
}

TEST(EvalReports, TablesLinkEveryMapAndCloud) {
  const std::string dir = ::igev::testing::CreateTestDir("report_eval");
  EvalReportOptions o;

  o.dir = JoinPath(dir, "stereo");
  testing::WriteFixtureStereoEval(o.dir);
  std::string html = ReadFileText(WriteStereoEvalReport(o).html_path);
  EXPECT_EQ(Count(html, "<tr>"), 2u + 2u + 7u);  // 2 header rows, 2 summary rows, 6 results + 1 failed
  EXPECT_NE(html.find("href=\"igev/Jadeplant__hard__error.png\""), std::string::npos);
  EXPECT_NE(html.find("src=\"gt/Motorcycle_disp.png\""), std::string::npos);
  EXPECT_NE(html.find("Broken/im1.png: cannot open"), std::string::npos);
  EXPECT_EQ(Count(html, "loading=\"lazy\""), 6u * 2 + 6u);
  EXPECT_EQ(Count(html, "class=\"sortable\""), 2u);

  o.dir = JoinPath(dir, "mvs");
  testing::WriteFixtureMvsEval(o.dir);
  html = ReadFileText(WriteMvsEvalReport(o).html_path);
  EXPECT_NE(html.find("src=\"teddy/igev-mvs_error.png\""), std::string::npos);
  EXPECT_NE(html.find("src=\"tsukuba/gt_disp.png\""), std::string::npos);
  fs::remove(JoinPath(o.dir, "teddy/sgbm_disp.png"));
  html = ReadFileText(WriteMvsEvalReport(o).html_path);
  EXPECT_EQ(html.find("teddy/sgbm_disp.png"), std::string::npos);  // a missing map is "-", not a broken image

  o.dir = JoinPath(dir, "dtu");
  testing::WriteFixtureDtuEval(o.dir);
  o.max_cloud_points = 1000;
  const ReportResult dr = WriteDtuEvalReport(o);
  html = ReadFileText(dr.html_path);
  EXPECT_NE(html.find("data-cloud=\"vis_004_s2d\""), std::string::npos);
  EXPECT_NE(html.find("igev_mvs009_l3.ply: cannot open"), std::string::npos);
  const json data = ReadDataJs(o.dir);
  ASSERT_EQ(data["eval_clouds"].size(), 4u);
  EXPECT_LE(data["eval_clouds"]["vis_001_d2s"]["count"].get<size_t>(), 1000u);
  // Only the first cloud loads when the page opens.
  EXPECT_NE(html.find("<script src=\"report/data.js\"></script>"), std::string::npos);
  EXPECT_EQ(html.find("vis_001_d2s.js\"></script>"), std::string::npos);
  EXPECT_EQ(dr.total_bytes - dr.startup_bytes, fs::file_size(JoinPath(o.dir, "report/vis_001_s2d.js")) +
                                                   fs::file_size(JoinPath(o.dir, "report/vis_004_d2s.js")) +
                                                   fs::file_size(JoinPath(o.dir, "report/vis_004_s2d.js")));

  o.dir = JoinPath(dir, "nothing");
  CreateDirs(o.dir);
  EXPECT_THROW(WriteStereoEvalReport(o), DataError);
}

}  // namespace
}  // namespace igev::report
