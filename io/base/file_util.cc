#include "io/base/file_util.h"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cctype>
#include <cstdio>
#include <filesystem>
#include <sstream>

#include "io/base/check.h"

namespace igev {
namespace fs = std::filesystem;
namespace {

std::string TemporaryName(const std::string& path) {
  static std::atomic<int> counter{0};
  const fs::path p(path);
  // Keep the extension last so that writers that choose a format by extension still work.
  return (p.parent_path() / (p.stem().string() + ".tmp." + std::to_string(::getpid()) + "." +
                             std::to_string(counter++) + p.extension().string()))
      .string();
}

void SyncFile(const std::string& path) {
  const int fd = ::open(path.c_str(), O_RDONLY);
  if (fd >= 0) {
    ::fsync(fd);
    ::close(fd);
  }
}

void CommitTemporary(const std::string& tmp, const std::string& path) {
  SyncFile(tmp);
  std::error_code ec;
  fs::rename(tmp, path, ec);
  if (ec) {
    fs::remove(tmp, ec);
    THROW_DATA_ERROR(path) << "cannot rename temporary file into place: " << ec.message();
  }
}

}  // namespace

void WriteFileAtomically(const std::string& path, const std::function<void(std::ostream&)>& write,
                         bool binary) {
  const std::string tmp = TemporaryName(path);
  try {
    {
      std::ofstream out(tmp, binary ? std::ios::binary | std::ios::out : std::ios::out);
      if (!out) THROW_DATA_ERROR(path) << "cannot open for writing (temporary " << tmp << ")";
      write(out);
      out.flush();
      if (!out) THROW_DATA_ERROR(path) << "write failed (disk full?)";
    }
    CommitTemporary(tmp, path);
  } catch (...) {
    std::error_code ec;
    fs::remove(tmp, ec);
    throw;
  }
}

void WriteFileAtomicallyVia(const std::string& path,
                            const std::function<void(const std::string& tmp_path)>& write) {
  const std::string tmp = TemporaryName(path);
  try {
    write(tmp);
    if (!fs::exists(tmp)) THROW_DATA_ERROR(path) << "writer did not create the file";
    CommitTemporary(tmp, path);
  } catch (...) {
    std::error_code ec;
    fs::remove(tmp, ec);
    throw;
  }
}

std::ifstream OpenInputFile(const std::string& path, bool binary) {
  if (!fs::exists(path)) THROW_DATA_ERROR(path) << "file does not exist";
  if (fs::is_directory(path)) THROW_DATA_ERROR(path) << "is a directory, expected a file";
  std::ifstream in(path, binary ? std::ios::binary | std::ios::in : std::ios::in);
  if (!in) THROW_DATA_ERROR(path) << "cannot open for reading";
  return in;
}

std::vector<uint8_t> ReadFileBytes(const std::string& path) {
  std::ifstream in = OpenInputFile(path);
  in.seekg(0, std::ios::end);
  const std::streamoff size = in.tellg();
  in.seekg(0, std::ios::beg);
  std::vector<uint8_t> bytes(static_cast<size_t>(std::max<std::streamoff>(size, 0)));
  if (!bytes.empty() && !in.read(reinterpret_cast<char*>(bytes.data()), size)) {
    THROW_DATA_ERROR(path) << "read failed";
  }
  return bytes;
}

std::string ReadFileText(const std::string& path) {
  const std::vector<uint8_t> bytes = ReadFileBytes(path);
  return std::string(bytes.begin(), bytes.end());
}

bool FileExists(const std::string& path) { return fs::is_regular_file(path); }
bool DirExists(const std::string& path) { return fs::is_directory(path); }

void CreateDirs(const std::string& path) {
  std::error_code ec;
  fs::create_directories(path, ec);
  if (ec && !fs::is_directory(path)) THROW_DATA_ERROR(path) << "cannot create directory: " << ec.message();
}

std::string JoinPath(const std::string& a, const std::string& b) { return (fs::path(a) / b).string(); }

std::string LowerExtension(const std::string& path) {
  std::string ext = fs::path(path).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
  return ext;
}

}  // namespace igev
