#include "apps/app_util.h"

#include <cstdlib>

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

}  // namespace igev::apps
