// Small helpers shared by the command-line apps (no LibTorch).
#pragma once

#include <string>

namespace igev::apps {

// Folder of the project's shipped default models: $IGEV_MODEL_DIR if set, else <source>/data/models
// (compiled in).
std::string DefaultModelDir();

// Path of the shipped default model `<dir>/<name>.ckpt` or `.pth`, or "" if absent.
std::string DefaultModelPath(const std::string& name);

}  // namespace igev::apps
