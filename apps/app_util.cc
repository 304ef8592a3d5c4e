#include "apps/app_util.h"

#include <cstdlib>
#include <exception>
#include <iostream>

#include "io/base/check.h"
#include "io/base/file_util.h"

namespace igev::apps {

std::string DefaultModelDir() {
  const char* env = std::getenv("IGEV_MODEL_DIR");
  if (env != nullptr && *env != '\0') return env;
  return IGEV_DEFAULT_MODEL_DIR;
}

std::string DefaultModelPath(const std::string& name) {
  for (const char* ext : {".ckpt", ".pth"}) {
    const std::string path = JoinPath(DefaultModelDir(), name + ext);
    if (FileExists(path)) return path;
  }
  return "";
}

int RunReportingErrors(const char* program, const std::function<int()>& body) {
  try {
    return body();
  } catch (const DataError& e) {
    std::cerr << program << ": bad input: " << e.what() << std::endl;
  } catch (const std::exception& e) {
    std::cerr << program << ": error: " << e.what() << std::endl;
  }
  return EXIT_FAILURE;
}

}  // namespace igev::apps
