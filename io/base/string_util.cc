#include "io/base/string_util.h"

#include <cmath>
#include <cstdlib>

namespace igev {

std::string Trim(const std::string& s) {
  const size_t b = s.find_first_not_of(" \t\r\n");
  if (b == std::string::npos) return "";
  const size_t e = s.find_last_not_of(" \t\r\n");
  return s.substr(b, e - b + 1);
}

bool ParseDouble(const std::string& text, double* value) {
  const std::string t = Trim(text);
  if (t.empty()) return false;
  char* end = nullptr;
  *value = std::strtod(t.c_str(), &end);
  return end != t.c_str() && *end == '\0' && std::isfinite(*value);
}

bool ParseInt(const std::string& text, int* value) {
  double v = 0;
  if (!ParseDouble(text, &v) || v != std::floor(v) || std::abs(v) > 1e9) return false;
  *value = static_cast<int>(v);
  return true;
}

}  // namespace igev
