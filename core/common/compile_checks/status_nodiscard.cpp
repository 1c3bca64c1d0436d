// Compile check for core/common/status.h: built by ctest (core/common/CMakeLists.txt), not linked.
// With -DIGNORE_STATUS or -DIGNORE_RESULT it drops a returned failure on the floor, which must not
// compile under -Werror; without either it uses both and must compile.
#include "core/common/status.h"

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
