#include "tests/testing.h"

#include <unistd.h>

#include <atomic>
#include <cstdlib>
#include <filesystem>
#include <mutex>
#include <vector>

#include "io/base/check.h"

namespace igev::testing {
namespace fs = std::filesystem;
namespace {

// Leaked on purpose: the Cleaner below runs at exit and must still see the list (a function-local
// static vector could be destroyed before it).
std::vector<std::string>& DirsToRemove() {
  static auto* dirs = new std::vector<std::string>;
  return *dirs;
}

struct Cleaner {
  ~Cleaner() {
    if (std::getenv("IGEV_KEEP_TEST_DIRS") != nullptr) return;
    for (const std::string& d : DirsToRemove()) {
      std::error_code ec;
      fs::remove_all(d, ec);
    }
  }
};
Cleaner cleaner;

}  // namespace

std::string SourceDir() {
  const char* env = std::getenv("IGEV_SOURCE_DIR");
  return env ? std::string(env) : fs::current_path().string();
}

std::string SharedDir() {
  const char* env = std::getenv("IGEV_SHARED_DIR");
  fs::path dir = env ? fs::path(env) : fs::path(SourceDir()) / ".." / "shared";
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) return "";
  return fs::canonical(dir, ec).string();
}

std::string SharedPath(const std::string& relative) {
  const std::string dir = SharedDir();
  if (dir.empty()) return "";
  const fs::path p = fs::path(dir) / relative;
  std::error_code ec;
  return fs::exists(p, ec) ? p.string() : "";
}

bool SharedRequired() {
  const char* env = std::getenv("IGEV_REQUIRE_SHARED");
  return env != nullptr && std::string(env) == "1";
}

std::string CreateTestDir(const std::string& name) {
  static std::atomic<int> counter{0};
  static std::mutex mutex;
  const fs::path dir = fs::temp_directory_path() /
                       ("igev_test_" + name + "_" + std::to_string(::getpid()) + "_" + std::to_string(counter++));
  fs::remove_all(dir);
  fs::create_directories(dir);
  std::lock_guard<std::mutex> lock(mutex);
  DirsToRemove().push_back(dir.string());
  return dir.string();
}

void ExpectDataError(const std::function<void()>& f, const std::string& needle) {
  try {
    f();
    ADD_FAILURE() << "expected a DataError mentioning '" << needle << "'";
  } catch (const DataError& e) {
    EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
  }
}

void ExpectDataErrorMentioning(const std::function<void()>& f, const std::vector<std::string>& parts) {
  try {
    f();
    ADD_FAILURE() << "expected a DataError";
  } catch (const DataError& e) {
    for (const std::string& part : parts) {
      EXPECT_NE(std::string(e.what()).find(part), std::string::npos) << "'" << e.what() << "' lacks '" << part << "'";
    }
  }
}

void ExpectDataErrorFrom(const std::function<void()>& f, const std::string& source, const std::string& needle) {
  try {
    f();
    ADD_FAILURE() << "no error for " << source << " (expected '" << needle << "')";
  } catch (const DataError& e) {
    const std::string what = e.what();
    EXPECT_EQ(what.rfind(source, 0), 0u) << what;
    EXPECT_NE(what.find(needle), std::string::npos) << "'" << needle << "' not in: " << what;
  }
}

}  // namespace igev::testing
