// Compile check for core/common/status.h: built by ctest (core/common/CMakeLists.txt), not linked.
// With -DIGNORE_STATUS or -DIGNORE_RESULT it drops a returned failure on the floor, which must not
// compile under -Werror; without either it uses both and must compile (and checks, on the MCU
// build, that a Status owns nothing).
#include "core/common/status.h"

#include <type_traits>

#if defined(UWB_MCU_BUILD) && UWB_MCU_BUILD
// The MCU Status is a code and a pointer to a static message: free to copy, nothing owned.
static_assert(std::is_trivially_copyable_v<uwb::Status>, "MCU Status must not own storage");
static_assert(sizeof(uwb::Status) <= 2 * sizeof(void*), "MCU Status is a code and a pointer");
static_assert(!UWB_STATUS_OWNED_MESSAGES, "no owned messages on the MCU build");
#else
static_assert(UWB_STATUS_OWNED_MESSAGES, "host builds have owned messages");
#endif

namespace {
uwb::Status Check() { return uwb::Status(uwb::StatusCode::kInternal, "x"); }
uwb::Result<int> Get() { return 1; }
}  // namespace

int main() {
#if defined(IGNORE_STATUS)
  Check();
#elif defined(IGNORE_RESULT)
  Get();
#else
  Check().IgnoreError();  // the one allowed way to drop a failure
  return Get().ok() ? 0 : 1;
#endif
  return 0;
}
