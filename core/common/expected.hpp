// Errors as values for host-only core code (identification, files). Unlike core's Status
// (static messages for the device), an Error carries a formatted message that names the line,
// column, key or parameter at fault, e.g. "line 12, column 3 ('position_m'): 'abc' is not a
// number".
#pragma once

#include <optional>
#include <string>
#include <utility>

#include "core/common/status.hpp"

namespace motorlab {

struct Error {
  ErrorCode code = ErrorCode::kOk;
  std::string message;
};

// A value or an Error; never throws. Access value() only after checking ok().
template <class T>
class [[nodiscard]] Expected {
 public:
  Expected(T value) : value_(std::move(value)) {}      // NOLINT(google-explicit-constructor)
  Expected(Error error) : error_(std::move(error)) {}  // NOLINT(google-explicit-constructor)

  bool ok() const { return value_.has_value(); }
  explicit operator bool() const { return ok(); }
  const T& value() const { return *value_; }
  T& value() { return *value_; }
  const T* operator->() const { return &*value_; }
  T* operator->() { return &*value_; }
  const Error& error() const { return error_; }

 private:
  std::optional<T> value_;
  Error error_;
};

inline Error makeError(ErrorCode code, std::string message) {
  return {code, std::move(message)};
}

}  // namespace motorlab
