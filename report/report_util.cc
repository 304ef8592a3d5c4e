#include "report/report_util.h"

#include <filesystem>

#include "io/base/check.h"
#include "io/base/file_util.h"
#include "io/base/logging.h"
#include "report/html.h"

namespace igev::report::internal {
namespace fs = std::filesystem;

nlohmann::json ReadJsonFile(const std::string& path) {
  const std::string text = ReadFileText(path);
  try {
    return nlohmann::json::parse(text);
  } catch (const nlohmann::json::exception& e) {
    THROW_DATA_ERROR(path) << "not valid JSON: " << e.what();
  }
}

double Num(const nlohmann::json& j, const std::string& key) {
  if (!j.is_object()) return std::numeric_limits<double>::quiet_NaN();
  const auto it = j.find(key);
  if (it == j.end() || !it->is_number()) return std::numeric_limits<double>::quiet_NaN();
  return it->get<double>();
}

std::string Str(const nlohmann::json& j, const std::string& key, const std::string& fallback) {
  if (!j.is_object()) return fallback;
  const auto it = j.find(key);
  if (it == j.end() || !it->is_string()) return fallback;
  return it->get<std::string>();
}

void WriteText(const std::string& dir, const std::string& relative, const std::string& text,
               std::set<std::string>* written) {
  WriteFileAtomically(JoinPath(dir, relative), [&](std::ostream& out) { out << text; }, false);
  written->insert(relative);
}

void FinishPage(const std::string& dir, const std::string& body, const std::string& tail, const std::string& budget_text,
                const std::set<std::string>& startup_exclude, std::set<std::string>* written, ReportResult* result) {
  // Sizes of what is already written (report/), plus the page itself.
  uint64_t assets = 0, excluded = 0;
  std::error_code ec;
  for (const std::string& relative : *written) {
    const uint64_t size = fs::file_size(JoinPath(dir, relative), ec);
    if (ec) continue;
    assets += size;
    if (startup_exclude.count(relative)) excluded += size;
  }
  const auto footer = [&](uint64_t html_bytes) {
    const uint64_t total = assets + html_bytes;
    return "<footer>Page size: " + FormatBytes(total) + " (report.html and report/), of which " +
           FormatBytes(total - excluded) + " load when the page opens" +
           (excluded > 0 ? " (the rest on request)" : std::string()) + ". " + budget_text +
           " Written by igev_report; regenerate with the command that wrote it.</footer>\n";
  };
  // The footer states the page's own size; its digits change the size by a few bytes at most, so one
  // refinement makes it exact in practice.
  std::string html = body + footer(body.size() + tail.size()) + tail;
  html = body + footer(html.size()) + tail;
  WriteText(dir, "report.html", html, written);
  RemoveStaleFiles(dir, *written);
  result->html_path = JoinPath(dir, "report.html");
  result->total_bytes = ReportBytes(dir);
  result->startup_bytes = result->total_bytes - excluded;
  LOG_INFO << "Wrote " << result->html_path << " (" << FormatBytes(result->total_bytes) << " with report/)";
}

}  // namespace igev::report::internal
