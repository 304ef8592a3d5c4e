#include "io/base/check.h"

#include <cstring>

namespace igev::internal {

std::string CheckPrefix(const char* file, int line, const char* condition) {
  const char* base = std::strrchr(file, '/');
  return "[" + std::string(base ? base + 1 : file) + ":" + std::to_string(line) + "] Check failed: " +
         condition + " ";
}

}  // namespace igev::internal
