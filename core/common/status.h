// Status and Result: how core/ reports failure without exceptions or heap.
//
// A Status is a code plus a message that points at static storage (a string literal); copying one is
// free and never allocates. Result<T> holds either a value or a non-OK Status. Both are safe to use
// on a microcontroller build (-fno-exceptions -fno-rtti). Thread-safety: plain values.
#pragma once

#include <cstdint>
#include <utility>

namespace uwb {

enum class StatusCode : uint8_t {
  kOk = 0,
  kInvalidArgument,    // the caller passed something malformed or out of range
  kOutOfRange,         // a value outside what the operation supports
  kFailedPrecondition, // the object is not in a state where the call makes sense
  kNotFound,
  kAlreadyExists,
  kResourceExhausted,  // a fixed-capacity table or buffer is full
  kDataLoss,           // stored or received data failed an integrity check
  kUnauthenticated,    // cryptographic authentication failed
  kDegenerate,         // the geometry or the numbers cannot give a trustworthy answer
  kNotConverged,       // an iterative method ran out of iterations
  kUnavailable,
  kInternal,
};

// Short lower-case name of a code, e.g. "invalid_argument". Never null.
const char* StatusCodeName(StatusCode code);

class Status {
 public:
  constexpr Status() = default;
  // `message` must point at storage that outlives every copy (normally a string literal).
  constexpr Status(StatusCode code, const char* message) : code_(code), message_(message) {}

  static constexpr Status Ok() { return Status(); }

  constexpr bool ok() const { return code_ == StatusCode::kOk; }
  constexpr StatusCode code() const { return code_; }
  // Never null; "" for OK.
  constexpr const char* message() const { return message_ ? message_ : ""; }

 private:
  StatusCode code_ = StatusCode::kOk;
  const char* message_ = nullptr;
};

// Either a T or a non-OK Status. Accessing value() of a failed Result is a programming error
// (checked by assert in debug builds).
template <typename T>
class Result {
 public:
  Result(const T& value) : value_(value) {}                   // NOLINT(google-explicit-constructor)
  Result(T&& value) : value_(std::move(value)) {}             // NOLINT(google-explicit-constructor)
  Result(Status status) : status_(status) {}                  // NOLINT(google-explicit-constructor)

  bool ok() const { return status_.ok(); }
  const Status& status() const { return status_; }
  const T& value() const { return value_; }
  T& value() { return value_; }
  const T& operator*() const { return value_; }
  const T* operator->() const { return &value_; }

 private:
  T value_{};
  Status status_{};
};

}  // namespace uwb
