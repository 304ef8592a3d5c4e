// HTML building blocks shared by the report pages: escaping, relative URLs, number formats, sortable
// tables, the page shell and its assets (report/assets/, compiled in; three.js copied from Debian).
#pragma once

#include <cstdint>
#include <set>
#include <string>
#include <vector>

namespace igev::report {

std::string HtmlEscape(const std::string& text);
// A relative path as a URL: each segment percent-encoded (RFC 3986 unreserved characters kept), '/'
// kept, so file names with spaces, '#' or '%' still load from a file:// page.
std::string UrlPath(const std::string& relative_path);

// "1.23 MB" etc. (powers of 1000, as file managers show).
std::string FormatBytes(uint64_t bytes);
// Fixed decimals; "-" for NaN / infinity.
std::string Fixed(double value, int decimals);
// Seconds as "0.8 s", "42 s", "3 min 05 s", "1 h 02 min".
std::string FormatSeconds(double seconds);
// 1234567 -> "1 234 567" (thin spaces are not needed in a table; plain spaces).
std::string FormatCount(uint64_t count);

// A table that report.js makes sortable (click a header): each cell carries its sort key, numbers
// sort numerically, empty keys last.
class HtmlTable {
 public:
  explicit HtmlTable(std::vector<std::string> headers, std::string css_class = "");
  // Starts a row; `attributes` is inserted into the <tr> tag (e.g. data-view="3").
  HtmlTable& Row(const std::string& attributes = "");
  // A text cell (escaped); `sort_key` defaults to the text.
  HtmlTable& Cell(const std::string& text);
  // A number cell: shown with `decimals` decimals (and `suffix`), sorted by value; NaN shows "-".
  HtmlTable& Number(double value, int decimals, const std::string& suffix = "");
  // A cell of raw HTML (images, links) with an explicit sort key.
  HtmlTable& Raw(const std::string& html, const std::string& sort_key = "");
  std::string Render() const;
  size_t rows() const { return rows_.size(); }

 private:
  struct Cell_ {
    std::string html, key;
    bool numeric = false;
  };
  std::vector<std::string> headers_;
  std::string css_class_;
  std::vector<std::pair<std::string, std::vector<Cell_>>> rows_;
};

// A two-column "name | value" table (not sortable) for a summary.
std::string KeyValueTable(const std::vector<std::pair<std::string, std::string>>& rows);

// The assets of report/assets/ (generated into the build, see report/CMakeLists.txt).
const std::string& ReportScript();  // report.js
const std::string& ReportStyle();   // report.css

// Writes the page's asset folder <dir>/report/: report.js and report.css, and when the 3-D viewer is
// wanted, three.min.js, OrbitControls.js and PLYLoader.js from `three_js_dir` (see
// WorkspaceReportOptions). Returns whether three.js was found; adds the written file names (relative
// to <dir>) to `written`. Throws DataError naming a three.js file that exists but cannot be copied.
bool WriteAssets(const std::string& dir, bool with_viewer, const std::string& three_js_dir,
                 std::set<std::string>* written);
// The <script> files of the 3-D viewer that WriteAssets copies, in load order (relative to <dir>).
std::vector<std::string> ViewerScripts();
// The folder WriteAssets copies three.js from.
std::string ThreeJsDir(const std::string& option);

// <!doctype html> ... up to <body>: the error trap (first script of the page, so that it sees every
// failure: scripts, images, uncaught exceptions, console.error), report.css, `title`.
std::string PageHead(const std::string& title);
// The <script> tags of the given files (relative to the page) in order, then report.js, and the
// status element that report.js fills after its self-check; closes </body></html>.
std::string PageTail(const std::vector<std::string>& scripts);

// Total size in bytes of report.html and every file under <dir>/report/.
uint64_t ReportBytes(const std::string& dir);
// Removes files under <dir>/report/ (recursively) that are not in `written` (paths relative to
// <dir>), so a rerun leaves no stale clouds or thumbnails. Only when <dir>/report/.igev_report
// exists (the marker WriteAssets leaves), so a folder of the user's named report/ is never touched.
void RemoveStaleFiles(const std::string& dir, const std::set<std::string>& written);

}  // namespace igev::report
