#include "report/html.h"

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <sstream>

#include "io/base/check.h"
#include "io/base/file_util.h"
#include "io/base/logging.h"

namespace igev::report {
namespace fs = std::filesystem;
namespace {

constexpr const char* kMarker = "report/.igev_report";

// The three.js files the viewer needs, relative to Debian's /usr/share/javascript/three (libjs-three
// 111: build/three.min.js is a link to ../three.min.js; the examples' non-module scripts attach
// THREE.OrbitControls and THREE.PLYLoader to the global THREE).
struct ThreeFile {
  const char* source;
  const char* target;
};
constexpr ThreeFile kThreeFiles[] = {
    {"three.min.js", "three.min.js"},
    {"examples/js/controls/OrbitControls.js", "OrbitControls.js"},
    {"examples/js/loaders/PLYLoader.js", "PLYLoader.js"},
};

// The error trap: the page's first script. It records load failures of scripts and images (error
// events do not bubble, but a capturing listener on window sees them), uncaught exceptions and
// rejections, and console.error / console.warn (three.js reports shader and WebGL problems there);
// report.js shows them and turns them into the page's status.
constexpr const char* kErrorTrap = R"JS(<script>
window.IGEV_ERRORS = [];
window.IGEV_T0 = Date.now();
window.addEventListener('error', function (e) {
  var t = e.target;
  if (t && t !== window && (t.src || t.href)) {
    IGEV_ERRORS.push('failed to load ' + decodeURI(t.src || t.href));
  } else if (e.message === 'Script error.' && !e.filename) {
    // Chromium hides the details of errors in file:// scripts from the page (each file is its own
    // origin); the console has them.
    IGEV_ERRORS.push('Script error in one of the report/ scripts (details in the browser console)');
  } else {
    IGEV_ERRORS.push((e.message || 'error') + ' (' + (e.filename || '') + ':' + (e.lineno || 0) + ')');
  }
}, true);
window.addEventListener('unhandledrejection', function (e) { IGEV_ERRORS.push('unhandled rejection: ' + e.reason); });
['error', 'warn'].forEach(function (level) {
  var original = console[level];
  console[level] = function () {
    IGEV_ERRORS.push('console.' + level + ': ' + Array.prototype.join.call(arguments, ' '));
    original.apply(console, arguments);
  };
});
</script>
)JS";

}  // namespace

std::string HtmlEscape(const std::string& text) {
  std::string out;
  out.reserve(text.size());
  for (char c : text) {
    switch (c) {
      case '&': out += "&amp;"; break;
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '"': out += "&quot;"; break;
      case '\'': out += "&#39;"; break;
      default: out += c;
    }
  }
  return out;
}

std::string UrlPath(const std::string& relative_path) {
  static const char kHex[] = "0123456789ABCDEF";
  std::string out;
  for (unsigned char c : relative_path) {
    if (std::isalnum(c) || c == '-' || c == '_' || c == '.' || c == '~' || c == '/') {
      out += static_cast<char>(c);
    } else {
      out += '%';
      out += kHex[c >> 4];
      out += kHex[c & 15];
    }
  }
  return out;
}

std::string FormatBytes(uint64_t bytes) {
  char buf[32];
  if (bytes < 1000) {
    std::snprintf(buf, sizeof(buf), "%llu B", static_cast<unsigned long long>(bytes));
  } else if (bytes < 1000 * 1000) {
    std::snprintf(buf, sizeof(buf), "%.1f kB", bytes / 1e3);
  } else if (bytes < 1000ull * 1000 * 1000) {
    std::snprintf(buf, sizeof(buf), "%.1f MB", bytes / 1e6);
  } else {
    std::snprintf(buf, sizeof(buf), "%.2f GB", bytes / 1e9);
  }
  return buf;
}

std::string Fixed(double value, int decimals) {
  if (!std::isfinite(value)) return "-";
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%.*f", decimals, value);
  return buf;
}

std::string FormatSeconds(double seconds) {
  if (!std::isfinite(seconds) || seconds < 0) return "-";
  char buf[64];
  if (seconds < 10) {
    std::snprintf(buf, sizeof(buf), "%.1f s", seconds);
  } else if (seconds < 60) {
    std::snprintf(buf, sizeof(buf), "%.0f s", seconds);
  } else if (seconds < 3600) {
    const long s = std::lround(seconds);
    std::snprintf(buf, sizeof(buf), "%ld min %02ld s", s / 60, s % 60);
  } else {
    const long m = std::lround(seconds / 60);
    std::snprintf(buf, sizeof(buf), "%ld h %02ld min", m / 60, m % 60);
  }
  return buf;
}

std::string FormatCount(uint64_t count) {
  std::string digits = std::to_string(count), out;
  for (size_t i = 0; i < digits.size(); ++i) {
    if (i > 0 && (digits.size() - i) % 3 == 0) out += ' ';
    out += digits[i];
  }
  return out;
}

HtmlTable::HtmlTable(std::vector<std::string> headers, std::string css_class)
    : headers_(std::move(headers)), css_class_(std::move(css_class)) {}

HtmlTable& HtmlTable::Row(const std::string& attributes) {
  rows_.push_back({attributes, {}});
  return *this;
}

HtmlTable& HtmlTable::Cell(const std::string& text) {
  THROW_CHECK(!rows_.empty()) << "Cell before Row";
  rows_.back().second.push_back({HtmlEscape(text), text, false});
  return *this;
}

HtmlTable& HtmlTable::Number(double value, int decimals, const std::string& suffix) {
  THROW_CHECK(!rows_.empty()) << "Number before Row";
  std::ostringstream key;
  key.precision(17);
  if (std::isfinite(value)) key << value;
  const std::string shown = std::isfinite(value) ? Fixed(value, decimals) + suffix : "-";
  rows_.back().second.push_back({HtmlEscape(shown), key.str(), true});
  return *this;
}

HtmlTable& HtmlTable::Raw(const std::string& html, const std::string& sort_key) {
  THROW_CHECK(!rows_.empty()) << "Raw before Row";
  rows_.back().second.push_back({html, sort_key, false});
  return *this;
}

std::string HtmlTable::Render() const {
  std::ostringstream out;
  out << "<table class=\"sortable" << (css_class_.empty() ? "" : " " + css_class_) << "\">\n<thead><tr>";
  for (const std::string& h : headers_) out << "<th title=\"click to sort\">" << HtmlEscape(h) << "</th>";
  out << "</tr></thead>\n<tbody>\n";
  for (const auto& [attributes, cells] : rows_) {
    out << "<tr" << (attributes.empty() ? "" : " " + attributes) << ">";
    for (const Cell_& c : cells) {
      out << "<td" << (c.numeric ? " class=\"num\"" : "") << " data-sort=\"" << HtmlEscape(c.key) << "\">" << c.html
          << "</td>";
    }
    out << "</tr>\n";
  }
  out << "</tbody></table>\n";
  return out.str();
}

std::string KeyValueTable(const std::vector<std::pair<std::string, std::string>>& rows) {
  std::ostringstream out;
  out << "<table class=\"kv\">\n";
  for (const auto& [k, v] : rows) out << "<tr><th>" << HtmlEscape(k) << "</th><td>" << HtmlEscape(v) << "</td></tr>\n";
  out << "</table>\n";
  return out.str();
}

std::vector<std::string> ViewerScripts() {
  std::vector<std::string> scripts;
  for (const ThreeFile& f : kThreeFiles) scripts.push_back(std::string("report/") + f.target);
  return scripts;
}

std::string ThreeJsDir(const std::string& option) {
  if (!option.empty()) return option;
  if (const char* env = std::getenv("IGEV_THREE_JS_DIR"); env != nullptr && *env != '\0') return env;
  return "/usr/share/javascript/three";
}

bool WriteAssets(const std::string& dir, bool with_viewer, const std::string& three_js_dir,
                 std::set<std::string>* written) {
  THROW_CHECK(written != nullptr);
  const std::string assets = JoinPath(dir, "report");
  const std::string marker = JoinPath(dir, kMarker);
  // Refuse to write into (and later clean) a report/ folder that some other tool or the user made.
  if (DirExists(assets) && !FileExists(marker) && !fs::is_empty(assets)) {
    throw Error(assets + " exists and was not written by the report (no " + kMarker +
                "); move it away to write the report");
  }
  CreateDirs(assets);
  WriteFileAtomically(marker, [](std::ostream& out) { out << "written by igev_report; files here are replaced\n"; },
                      false);
  written->insert(kMarker);
  WriteFileAtomically(JoinPath(assets, "report.js"), [](std::ostream& out) { out << ReportScript(); }, false);
  WriteFileAtomically(JoinPath(assets, "report.css"), [](std::ostream& out) { out << ReportStyle(); }, false);
  written->insert("report/report.js");
  written->insert("report/report.css");
  if (!with_viewer) return false;
  const std::string three = ThreeJsDir(three_js_dir);
  for (const ThreeFile& f : kThreeFiles) {
    if (!FileExists(JoinPath(three, f.source))) {
      LOG_WARNING << "no 3-D viewer in the report: " << JoinPath(three, f.source)
                  << " is missing (install Debian's libjs-three, or set IGEV_THREE_JS_DIR)";
      return false;
    }
  }
  for (const ThreeFile& f : kThreeFiles) {
    const std::string text = ReadFileText(JoinPath(three, f.source));
    WriteFileAtomically(JoinPath(assets, f.target), [&](std::ostream& out) { out << text; }, false);
    written->insert(std::string("report/") + f.target);
  }
  return true;
}

std::string PageHead(const std::string& title) {
  std::ostringstream out;
  out << "<!doctype html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n"
      << "<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n"
      << "<title>" << HtmlEscape(title) << "</title>\n"
      << kErrorTrap << "<link rel=\"stylesheet\" href=\"report/report.css\">\n</head>\n<body>\n";
  return out.str();
}

std::string PageTail(const std::vector<std::string>& scripts) {
  std::ostringstream out;
  out << "<div id=\"igev-status\" data-status=\"loading\" hidden></div>\n";
  for (const std::string& s : scripts) out << "<script src=\"" << UrlPath(s) << "\"></script>\n";
  out << "<script src=\"report/report.js\"></script>\n</body>\n</html>\n";
  return out.str();
}

uint64_t ReportBytes(const std::string& dir) {
  uint64_t total = 0;
  std::error_code ec;
  const std::string html = JoinPath(dir, "report.html");
  if (FileExists(html)) total += fs::file_size(html, ec);
  const std::string assets = JoinPath(dir, "report");
  if (DirExists(assets)) {
    for (const auto& e : fs::recursive_directory_iterator(assets, ec)) {
      if (e.is_regular_file(ec)) total += e.file_size(ec);
    }
  }
  return total;
}

void RemoveStaleFiles(const std::string& dir, const std::set<std::string>& written) {
  const std::string assets = JoinPath(dir, "report");
  if (!FileExists(JoinPath(dir, kMarker))) return;
  std::vector<fs::path> stale;
  std::error_code ec;
  for (const auto& e : fs::recursive_directory_iterator(assets, ec)) {
    if (!e.is_regular_file(ec)) continue;
    const std::string relative = fs::relative(e.path(), dir, ec).generic_string();
    if (!written.count(relative)) stale.push_back(e.path());
  }
  for (const fs::path& p : stale) {
    LOG_DEBUG << "removing stale report file " << p.string();
    fs::remove(p, ec);
  }
}

}  // namespace igev::report
