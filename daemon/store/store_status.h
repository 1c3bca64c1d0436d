// StoreStatus / StoreResult<T>: how the gateway store reports failure at its API.
//
// The store is host-only code. It uses exceptions internally (the sqlite wrapper throws SqliteError)
// but no public Store call throws for an expected failure: each returns a StoreStatus or a
// StoreResult<T>. Unlike uwb::Status (core/, static messages only) a StoreStatus owns a std::string
// message so that it can name the field and the value at fault, e.g.
//   invalid_argument: anchor id "A-very-long-id..." is 40 characters, at most 32 allowed
// Codes are uwb::StatusCode:
//   kNotFound            no such anchor/device/site/revision/setting
//   kAlreadyExists       duplicate anchor id, site name, short address, device already at an anchor
//   kInvalidArgument     malformed input (id too long, non-finite coordinate, bad JSON, ...)
//   kFailedPrecondition  expected version mismatch, wrong device state, database newer than the code
//   kDataLoss            the database file is corrupt or not a database
//   kUnavailable         database locked by another process/writer
//   kResourceExhausted   disk full
//   kInternal            any other SQLite failure
// Thread-safety: plain values.
#pragma once

#include <cassert>
#include <optional>
#include <string>
#include <utility>

#include "core/common/status.h"

namespace uwb {

class StoreStatus {
 public:
  StoreStatus() = default;
  StoreStatus(StatusCode code, std::string message) : code_(code), message_(std::move(message)) {}

  static StoreStatus Ok() { return StoreStatus(); }

  bool ok() const { return code_ == StatusCode::kOk; }
  StatusCode code() const { return code_; }
  const std::string& message() const { return message_; }
  // "ok" or "<code name>: <message>".
  std::string ToString() const;

 private:
  StatusCode code_ = StatusCode::kOk;
  std::string message_;
};

// Either a T or a non-OK StoreStatus. value() of a failed result is a programming error (asserted).
template <typename T>
class StoreResult {
 public:
  StoreResult(T value) : value_(std::move(value)) {}                  // NOLINT(google-explicit-constructor)
  StoreResult(StoreStatus status) : status_(std::move(status)) {      // NOLINT(google-explicit-constructor)
    assert(!status_.ok());
  }

  bool ok() const { return value_.has_value(); }
  const StoreStatus& status() const { return status_; }

  T& value() & { assert(ok()); return *value_; }
  const T& value() const& { assert(ok()); return *value_; }
  // By value on a temporary, so `for (auto& x : *store.ListAnchors())` does not dangle.
  T value() && { assert(ok()); return std::move(*value_); }
  T& operator*() & { return value(); }
  const T& operator*() const& { return value(); }
  T operator*() && { return std::move(*this).value(); }
  T* operator->() { return &value(); }
  const T* operator->() const { return &value(); }

 private:
  std::optional<T> value_;
  StoreStatus status_;
};

}  // namespace uwb
