// File helpers: atomic writes (temporary name, then rename) so that no partially written file is
// ever left under its final name, and small path utilities.
#pragma once

#include <cstdint>
#include <fstream>
#include <functional>
#include <string>
#include <vector>

namespace igev {

// Writes a file atomically: the callback writes into a stream opened on "<path>.tmp.<pid>.<n>",
// which is flushed, fsync'ed and renamed onto `path` only if the callback returns normally.
// On any exception the temporary file is removed and the exception propagates.
void WriteFileAtomically(const std::string& path, const std::function<void(std::ostream&)>& write,
                         bool binary = true);

// Same, for writers that need a file name (e.g. OpenCV, Open3D): the callback receives a temporary
// path with the same extension as `path` and must create that file.
void WriteFileAtomicallyVia(const std::string& path, const std::function<void(const std::string& tmp_path)>& write);

// Reads a whole file into memory; throws DataError naming the file if it cannot be read.
std::vector<uint8_t> ReadFileBytes(const std::string& path);
std::string ReadFileText(const std::string& path);

// Opens a file for reading, throwing DataError("<path>: cannot open ...") on failure.
std::ifstream OpenInputFile(const std::string& path, bool binary = true);

bool FileExists(const std::string& path);
bool DirExists(const std::string& path);
// Creates a directory and its parents; no error if it exists.
void CreateDirs(const std::string& path);
std::string JoinPath(const std::string& a, const std::string& b);
// Extension with the dot, lower-cased (".png"), or "" if none.
std::string LowerExtension(const std::string& path);

}  // namespace igev
