// CKPT_DATA_ERROR(source) << "what": throws igev::DataError(source, what) at the end of the statement.
// (A local stand-in for io/base's THROW_DATA_ERROR, whose Thrower<DataError> does not compile
// because its destructor also instantiates the one-argument ErrorT constructor.)
#pragma once

#include <sstream>
#include <string>

#include "io/base/check.h"

namespace igev::ckpt::internal {

class DataErrorThrower {
 public:
  explicit DataErrorThrower(std::string source) : source_(std::move(source)) {}
  template <typename T>
  DataErrorThrower& operator<<(const T& value) {
    stream_ << value;
    return *this;
  }
  [[noreturn]] ~DataErrorThrower() noexcept(false) { throw DataError(source_, stream_.str()); }

 private:
  std::string source_;
  std::ostringstream stream_;
};

}  // namespace igev::ckpt::internal

#define CKPT_DATA_ERROR(source) ::igev::ckpt::internal::DataErrorThrower(source)
