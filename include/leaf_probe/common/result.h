// Expected failures are returned as values (docs/architecture.md section 9): a Result<T> holds either a value or an
// Error with a human-readable message and a code. Nothing in the core throws out of a public function for input it was
// given. Callers branch on the code, never on the message's text.
#pragma once

#include <optional>
#include <string>
#include <utility>
#include <variant>

namespace leaf_probe {

/// What kind of failure an Error is, for the callers that act on it (a cancelled job is resumed, a lost robot is
/// named as such); most failures are kFailed and only their message matters.
enum class ErrorCode {
  kFailed,              ///< anything else
  kCancelled,           ///< the job was cancelled (stop service, Ctrl-C, the action's cancel)
  kRobotLost,           ///< the robot's connection or state stream is gone
  kProtectiveStop,      ///< the robot is in a protective stop: the operator clears the cause and unlocks it
  kPlannerUnavailable,  ///< the planner could not be asked
  kInvalidInput,        ///< the caller's input is malformed
};

struct Error {
  std::string message;
  ErrorCode code = ErrorCode::kFailed;
};

template <typename T>
class Result {
 public:
  Result(T value) : storage_(std::move(value)) {}      // NOLINT(google-explicit-constructor): implicit by design
  Result(Error error) : storage_(std::move(error)) {}  // NOLINT(google-explicit-constructor)

  bool ok() const { return std::holds_alternative<T>(storage_); }
  explicit operator bool() const { return ok(); }

  const T& value() const& { return std::get<T>(storage_); }
  T& value() & { return std::get<T>(storage_); }
  T&& value() && { return std::get<T>(std::move(storage_)); }
  const T& operator*() const& { return value(); }
  T& operator*() & { return value(); }
  const T* operator->() const { return &value(); }
  T* operator->() { return &value(); }

  const std::string& error() const { return std::get<Error>(storage_).message; }
  ErrorCode code() const { return std::get<Error>(storage_).code; }
  /// The error, to pass on (message and code).
  const Error& failure() const { return std::get<Error>(storage_); }

 private:
  std::variant<T, Error> storage_;
};

/// Result of an operation that produces nothing but may fail.
class Status {
 public:
  Status() = default;
  Status(Error error) : error_(std::move(error)) {}  // NOLINT(google-explicit-constructor)
  static Status Ok() { return {}; }

  bool ok() const { return !error_.has_value(); }
  explicit operator bool() const { return ok(); }
  const std::string& error() const { return error_->message; }
  ErrorCode code() const { return error_->code; }
  /// The error, to pass on (message and code).
  const Error& failure() const { return *error_; }

 private:
  std::optional<Error> error_;
};

}  // namespace leaf_probe
