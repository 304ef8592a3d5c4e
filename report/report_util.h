// Internal helpers shared by the workspace and evaluation pages (not part of the public API).
#pragma once

#include <cmath>
#include <limits>
#include <set>
#include <string>

#include <nlohmann/json.hpp>

#include "report/report.h"

namespace igev::report::internal {

// Parses a JSON file; throws DataError naming it when it cannot be read or parsed.
nlohmann::json ReadJsonFile(const std::string& path);

// j[key] as a number, or NaN when absent / not a number.
double Num(const nlohmann::json& j, const std::string& key);
// j[key] as a string, or `fallback`.
std::string Str(const nlohmann::json& j, const std::string& key, const std::string& fallback = "");

// Writes `text` to <dir>/<relative> atomically and records `relative` in `written`.
void WriteText(const std::string& dir, const std::string& relative, const std::string& text,
               std::set<std::string>* written);

// Writes <dir>/report.html as `body` (PageHead and the content) + a footer stating the page's size
// and `budget_text` + `tail` (PageTail), fills the size fields of `result` and removes stale files of
// report/. `startup_exclude` are files (relative to dir) the page does not load when opened.
void FinishPage(const std::string& dir, const std::string& body, const std::string& tail, const std::string& budget_text,
                const std::set<std::string>& startup_exclude, std::set<std::string>* written, ReportResult* result);

}  // namespace igev::report::internal
