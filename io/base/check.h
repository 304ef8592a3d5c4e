// Error checking used by every library. Caller and data errors throw; nothing aborts.
//
//   THROW_CHECK(cond) << "context";        -> igev::Error("[file.cc:42] Check failed: cond context")
//   THROW_DATA_ERROR(path) << "what";       -> igev::DataError naming the offending file.
//
// DataError is what readers throw for bad input (truncated file, bad magic, wrong counts...);
// its message always starts with the file name so the user knows which input to fix.
#pragma once

#include <sstream>
#include <stdexcept>
#include <string>

namespace igev {

// Base of every error the project throws on purpose.
class Error : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Bad input data: the message names the file (or stream) and what is wrong with it.
class DataError : public Error {
 public:
  DataError(const std::string& source, const std::string& what)
      : Error(source + ": " + what), source_(source) {}
  const std::string& source() const { return source_; }

 private:
  std::string source_;
};

namespace internal {

// Collects a message with operator<< and throws when destroyed at the end of the full expression:
// igev::Error(prefix + message) for checks, igev::DataError(source, message) for data errors.
class Thrower {
 public:
  explicit Thrower(std::string prefix) : prefix_(std::move(prefix)) {}
  Thrower(std::string source, bool /*is_data*/) : source_(std::move(source)), is_data_(true) {}
  template <typename T>
  Thrower& operator<<(const T& value) {
    stream_ << value;
    return *this;
  }
  [[noreturn]] ~Thrower() noexcept(false) {
    if (is_data_) throw DataError(source_, stream_.str());
    throw Error(prefix_ + stream_.str());
  }

 private:
  std::string prefix_;
  std::string source_;
  bool is_data_ = false;
  std::ostringstream stream_;
};

std::string CheckPrefix(const char* file, int line, const char* condition);

}  // namespace internal
}  // namespace igev

#define THROW_CHECK(cond)                                                                   \
  if (cond) {                                                                               \
  } else                                                                                    \
    ::igev::internal::Thrower(::igev::internal::CheckPrefix(__FILE__, __LINE__, #cond))

#define THROW_CHECK_OP(a, op, b) \
  THROW_CHECK((a)op(b)) << "(" << (a) << " vs. " << (b) << ") "
#define THROW_CHECK_EQ(a, b) THROW_CHECK_OP(a, ==, b)
#define THROW_CHECK_NE(a, b) THROW_CHECK_OP(a, !=, b)
#define THROW_CHECK_LT(a, b) THROW_CHECK_OP(a, <, b)
#define THROW_CHECK_LE(a, b) THROW_CHECK_OP(a, <=, b)
#define THROW_CHECK_GT(a, b) THROW_CHECK_OP(a, >, b)
#define THROW_CHECK_GE(a, b) THROW_CHECK_OP(a, >=, b)

// Throws igev::DataError("<source>: <message>"). Use as THROW_DATA_ERROR(path) << "truncated";
#define THROW_DATA_ERROR(source) ::igev::internal::Thrower((source), true)

// Throws a DataError naming `source` unless cond holds.
#define DATA_CHECK(cond, source) \
  if (cond) {                    \
  } else                         \
    THROW_DATA_ERROR(source)
