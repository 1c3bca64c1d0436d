// Test helper for calls that return uwb::Status / uwb::Result<T>: OkOr(call, &error) is true when
// the call succeeded, else false with *error = the failure's message (left as it was on success),
// so an assertion can print and search the message. Header-only; for tests only.
#pragma once

#include <string>

#include "core/common/status.h"

namespace uwb::testing {

inline bool OkOr(const Status& s, std::string* error) {
  if (!s.ok()) *error = s.message();
  return s.ok();
}

template <typename T>
bool OkOr(const Result<T>& r, std::string* error) {
  return OkOr(r.status(), error);
}

}  // namespace uwb::testing
