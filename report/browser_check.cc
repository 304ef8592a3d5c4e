#include "report/browser_check.h"

#include <sys/wait.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <optional>
#include <regex>
#include <sstream>

#include <opencv2/imgcodecs.hpp>

#include "io/base/file_util.h"

namespace igev::report::testing {
namespace {

std::string ShellQuote(const std::string& s) {
  std::string out = "'";
  for (char c : s) {
    if (c == '\'') {
      out += "'\\''";
    } else {
      out += c;
    }
  }
  return out + "'";
}

std::string Unescape(std::string s) {
  const std::pair<const char*, const char*> entities[] = {
      {"&lt;", "<"}, {"&gt;", ">"}, {"&quot;", "\""}, {"&#39;", "'"}, {"&amp;", "&"}};
  for (const auto& [from, to] : entities) {
    for (size_t pos = 0; (pos = s.find(from, pos)) != std::string::npos; pos += std::string(to).size()) {
      s.replace(pos, std::string(from).size(), to);
    }
  }
  return s;
}

std::vector<std::string> ConsoleLines(const std::string& log, bool own) {
  std::vector<std::string> lines;
  std::istringstream in(log);
  std::string line;
  while (std::getline(in, line)) {
    if (line.find(":CONSOLE") == std::string::npos) continue;
    // Chromium's own note when the screenshot reads the software-rendered canvas back (SwiftShader
    // without a GPU process): a performance message of the GL driver, not of the page.
    if (line.find("GL Driver Message (OpenGL, Performance") != std::string::npos) continue;
    const bool is_own = line.find("\"igev-report: ") != std::string::npos;
    if (is_own == own) lines.push_back(line);
  }
  return lines;
}

}  // namespace

std::string FindChromium() {
  if (const char* env = std::getenv("IGEV_CHROMIUM"); env != nullptr && *env != '\0') return env;
  const char* path = std::getenv("PATH");
  std::istringstream dirs(path ? path : "/usr/bin:/bin");
  std::vector<std::string> folders;
  for (std::string d; std::getline(dirs, d, ':');) folders.push_back(d);
  for (const char* name : {"chromium", "chromium-browser", "google-chrome"}) {
    for (const std::string& d : folders) {
      const std::string candidate = JoinPath(d, name);
      if (FileExists(candidate)) return candidate;
    }
  }
  return "";
}

BrowserRun RunHeadless(const std::string& chromium, const std::string& url, const std::string& work_dir, int width,
                       int height, const std::string& extra_flags, int virtual_time_ms) {
  static int counter = 0;
  const std::string tag = std::to_string(counter++);
  const std::string profile = JoinPath(work_dir, "chromium-profile-" + tag);
  const std::string dom = JoinPath(work_dir, "dom-" + tag + ".html");
  const std::string log = JoinPath(work_dir, "chromium-" + tag + ".log");
  const std::string shot = JoinPath(work_dir, "screenshot-" + tag + ".png");
  std::ostringstream cmd;
  cmd << "timeout 120 " << ShellQuote(chromium)
      << " --headless --no-sandbox --disable-gpu --use-angle=swiftshader --enable-unsafe-swiftshader"
      << " --disable-background-networking --disable-component-update --disable-sync --disable-default-apps"
      << " --no-first-run --no-default-browser-check --hide-scrollbars --mute-audio"
      << " --user-data-dir=" << ShellQuote(profile) << " --enable-logging=stderr --v=0"
      << " --window-size=" << width << "," << height << " --virtual-time-budget=" << virtual_time_ms << " "
      << extra_flags << " --dump-dom --screenshot=" << ShellQuote(shot) << " " << ShellQuote(url) << " > "
      << ShellQuote(dom) << " 2> " << ShellQuote(log);
  BrowserRun run;
  const auto start = std::chrono::steady_clock::now();
  const int rc = std::system(cmd.str().c_str());
  run.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  run.exit_code = WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
  if (FileExists(dom)) run.dom = ReadFileText(dom);
  if (FileExists(log)) run.log = ReadFileText(log);
  if (FileExists(shot)) run.screenshot = cv::imread(shot, cv::IMREAD_COLOR);
  return run;
}

PageStatus ParseStatus(const std::string& dom) {
  PageStatus s;
  static const std::regex element(R"re(<div id="igev-status"([^>]*)>([\s\S]*?)</div>)re");
  std::smatch m;
  if (!std::regex_search(dom, m, element)) return s;
  s.found = true;
  const std::string attributes = m[1].str();
  s.text = Unescape(m[2].str());
  const auto attribute = [&](const std::string& name) {
    const std::regex a(name + R"re(="([^"]*)")re");
    std::smatch am;
    return std::regex_search(attributes, am, a) ? std::optional<std::string>(am[1].str()) : std::nullopt;
  };
  s.status = attribute("data-status").value_or("");
  if (const auto ms = attribute("data-load-ms")) s.load_ms = std::atof(ms->c_str());
  if (const auto canvas = attribute("data-canvas")) {
    int x = 0, y = 0, w = 0, h = 0;
    if (std::sscanf(canvas->c_str(), "%d,%d,%d,%d", &x, &y, &w, &h) == 4 && w > 0 && h > 0) {
      s.has_canvas = true;
      s.canvas = cv::Rect(x, y, w, h);
    }
  }
  return s;
}

std::vector<std::string> ForeignConsoleLines(const std::string& log) { return ConsoleLines(log, false); }
std::vector<std::string> PageConsoleLines(const std::string& log) { return ConsoleLines(log, true); }

CanvasJudgement JudgeCanvas(const cv::Mat& shot, const cv::Rect& region, const cv::Vec3b& background) {
  CanvasJudgement j;
  const cv::Rect r = region & cv::Rect(0, 0, shot.cols, shot.rows);
  if (shot.empty() || r.width < 8 || r.height < 8) return j;
  constexpr int kGrid = 8;
  int lit_rows[kGrid] = {0}, lit_columns[kGrid] = {0};
  size_t differing = 0;
  for (int gy = 0; gy < kGrid; ++gy) {
    for (int gx = 0; gx < kGrid; ++gx) {
      const int x0 = r.x + r.width * gx / kGrid, x1 = r.x + r.width * (gx + 1) / kGrid;
      const int y0 = r.y + r.height * gy / kGrid, y1 = r.y + r.height * (gy + 1) / kGrid;
      size_t count = 0;
      for (int y = y0; y < y1; ++y) {
        const cv::Vec3b* row = shot.ptr<cv::Vec3b>(y);
        for (int x = x0; x < x1; ++x) {
          const cv::Vec3b& p = row[x];
          if (std::abs(p[0] - background[0]) > 24 || std::abs(p[1] - background[1]) > 24 ||
              std::abs(p[2] - background[2]) > 24) {
            ++count;
          }
        }
      }
      differing += count;
      if (count > 0.005 * (x1 - x0) * (y1 - y0)) {
        ++j.cells;
        lit_rows[gy] = 1;
        lit_columns[gx] = 1;
      }
    }
  }
  for (int g = 0; g < kGrid; ++g) {
    j.rows += lit_rows[g];
    j.columns += lit_columns[g];
  }
  j.fraction = static_cast<double>(differing) / (static_cast<double>(r.width) * r.height);
  j.blank = !(j.cells >= 6 && j.rows >= 3 && j.columns >= 3);
  return j;
}

}  // namespace igev::report::testing
