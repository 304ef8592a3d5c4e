// Minimal thread-safe logging to stderr (libraries never write to std::cout).
//   LOG_INFO << "Processing view " << i;   LOG_WARNING << "Skipping " << name << ": " << why;
// The level threshold comes from SetLogLevel() or the IGEV_LOG_LEVEL environment variable
// (debug, info, warning, error); the default is info.
#pragma once

#include <sstream>
#include <string>

namespace igev {

enum class LogLevel { kDebug = 0, kInfo = 1, kWarning = 2, kError = 3 };

void SetLogLevel(LogLevel level);
LogLevel GetLogLevel();

namespace internal {
class LogMessage {
 public:
  explicit LogMessage(LogLevel level) : level_(level) {}
  ~LogMessage();
  template <typename T>
  LogMessage& operator<<(const T& value) {
    stream_ << value;
    return *this;
  }

 private:
  LogLevel level_;
  std::ostringstream stream_;
};
}  // namespace internal

// Prints a stage heading ("==== title ====") at info level.
void LogHeading(const std::string& title);

}  // namespace igev

#define IGEV_LOG(level)                                   \
  if (static_cast<int>(level) < static_cast<int>(::igev::GetLogLevel())) { \
  } else                                                  \
    ::igev::internal::LogMessage(level)
#define LOG_DEBUG IGEV_LOG(::igev::LogLevel::kDebug)
#define LOG_INFO IGEV_LOG(::igev::LogLevel::kInfo)
#define LOG_WARNING IGEV_LOG(::igev::LogLevel::kWarning)
#define LOG_ERROR IGEV_LOG(::igev::LogLevel::kError)
