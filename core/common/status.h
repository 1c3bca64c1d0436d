// Status and Result: how uwb code reports failure without exceptions.
//
// A Status is a code plus a message. On every build the message may point at static storage (a
// string literal); copying such a Status is free and never allocates. Host builds (everything not
// built with UWB_MCU_FLAGS, i.e. without UWB_MCU_BUILD) may also give a Status an owned, dynamic
// message that names the field and the value at fault; it is held as an immutable shared string, so
// copies share it (one atomic increment) and message() stays valid for as long as any copy lives.
// The MCU build (uwb_core_mcu, uwb_firmware_mcu) has static messages only: no heap, no <string>.
//
// Result<T> holds either a value or a non-OK Status. It stores the value in place (std::optional, no
// heap), so T need not be default-constructible. Reading the value of a failed Result is a
// programming error and traps in every build (including -DNDEBUG and the MCU build).
//
// Both types are [[nodiscard]]: ignoring a returned Status or Result is a compile error under
// -Werror. Where ignoring a failure is right, say so: `DoThing().IgnoreError();  // why`.
//
// Thread-safety: plain values; distinct copies may be used from different threads.
#pragma once

#include <cstdint>
#include <optional>
#include <type_traits>
#include <utility>

#if !defined(UWB_MCU_BUILD) || !UWB_MCU_BUILD
#define UWB_STATUS_OWNED_MESSAGES 1
#define UWB_STATUS_CONSTEXPR inline  // the shared_ptr member makes Status non-literal on the host
#include <memory>
#include <string>
#else
#define UWB_STATUS_OWNED_MESSAGES 0
#define UWB_STATUS_CONSTEXPR constexpr
#endif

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

// Stops the program: a broken invariant (e.g. the value of a failed Result was read). Works on
// every build, with no OS support: a trap instruction.
[[noreturn]] inline void StatusCheckFailed() { __builtin_trap(); }

class [[nodiscard]] Status {
 public:
  Status() = default;
  // `message` must point at storage that outlives every copy (normally a string literal).
  constexpr Status(StatusCode code, const char* message) : code_(code), message_(message) {}
#if UWB_STATUS_OWNED_MESSAGES
  // Host only: an owned message, e.g. "anchor id \"A-...\" is 40 characters, at most 32 allowed".
  Status(StatusCode code, std::string message)
      : code_(code), owned_(std::make_shared<const std::string>(std::move(message))) {
    message_ = owned_->c_str();
  }
#endif

  // Copies share the owned message. No move operations on purpose: a moved-from Status would keep
  // message_ pointing into a string it no longer owns, so a "move" is a copy.
  Status(const Status&) = default;
  Status& operator=(const Status&) = default;

  static UWB_STATUS_CONSTEXPR Status Ok() { return Status(); }

  UWB_STATUS_CONSTEXPR bool ok() const { return code_ == StatusCode::kOk; }
  UWB_STATUS_CONSTEXPR StatusCode code() const { return code_; }
  // Never null; "" for OK. Valid as long as this Status (or a copy of it) lives.
  UWB_STATUS_CONSTEXPR const char* message() const { return message_ ? message_ : ""; }
  // Marks a deliberately ignored failure; write why beside the call.
  UWB_STATUS_CONSTEXPR void IgnoreError() const {}

#if UWB_STATUS_OWNED_MESSAGES
  // "ok" or "<code name>: <message>", e.g. "not_found: no anchor A7".
  std::string ToString() const;
#endif

 private:
  StatusCode code_ = StatusCode::kOk;
  const char* message_ = nullptr;
#if UWB_STATUS_OWNED_MESSAGES
  std::shared_ptr<const std::string> owned_;  // set when the message is owned; message_ points into it
#endif
};

// Either a T or a non-OK Status. Built from an OK Status without a value it is a failure
// (kInternal), never "ok with a default T". value(), operator* and operator-> of a failed Result
// trap (StatusCheckFailed) in every build; check ok() first.
template <typename T>
class [[nodiscard]] Result {
  template <typename U>
  static constexpr bool kIsValueArg =
      std::is_constructible_v<T, U&&> && std::is_convertible_v<U&&, T> &&
      !std::is_same_v<std::remove_cvref_t<U>, Result> && !std::is_same_v<std::remove_cvref_t<U>, Status>;

 public:
  Result(const T& value) : value_(value) {}                              // NOLINT(google-explicit-constructor)
  Result(T&& value) : value_(std::move(value)) {}                        // NOLINT(google-explicit-constructor)
  template <typename U, std::enable_if_t<kIsValueArg<U> && !std::is_same_v<std::remove_cvref_t<U>, T>, int> = 0>
  Result(U&& value) : value_(std::in_place, std::forward<U>(value)) {}  // NOLINT(google-explicit-constructor)
  Result(Status status) : status_(std::move(status)) {                  // NOLINT(google-explicit-constructor)
    if (status_.ok()) status_ = Status(StatusCode::kInternal, "Result built from an OK Status without a value");
  }

  bool ok() const { return value_.has_value(); }
  // OK when a value is held; otherwise the failure.
  const Status& status() const { return status_; }
  // Marks a deliberately ignored result; write why beside the call.
  void IgnoreError() const {}

  T& value() & { Check(); return *value_; }
  const T& value() const& { Check(); return *value_; }
  // By value on a temporary, so `for (auto& x : *store.ListAnchors())` does not dangle.
  T value() && { Check(); return std::move(*value_); }
  T& operator*() & { return value(); }
  const T& operator*() const& { return value(); }
  T operator*() && { return std::move(*this).value(); }
  T* operator->() { return &value(); }
  const T* operator->() const { return &value(); }

 private:
  void Check() const {
    if (!value_.has_value()) StatusCheckFailed();
  }

  std::optional<T> value_;
  Status status_;
};

}  // namespace uwb
