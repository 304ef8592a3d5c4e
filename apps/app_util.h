// Small helpers shared by the command-line apps (no LibTorch).
#pragma once

#include <functional>
#include <string>

namespace igev::apps {

// Folder of the project's shipped default models: $IGEV_MODEL_DIR if set, else <source>/data/models
// (compiled in).
std::string DefaultModelDir();

// Path of the shipped default model `<dir>/<name>.ckpt` or `.pth`, or "" if absent.
std::string DefaultModelPath(const std::string& name);

// Runs a command's body and turns an exception that escapes it into one line on stderr and exit
// status 1, the same in every command: "<program>: bad input: <what>" for igev::DataError (a file or
// value the user gave; the message names it and the problem), "<program>: error: <what>" otherwise.
// Returns the body's status where it returns.
int RunReportingErrors(const char* program, const std::function<int()>& body);

}  // namespace igev::apps
