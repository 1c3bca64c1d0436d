#include "daemon/core/clock.h"

#include <ctime>

namespace uwb {
namespace {

int64_t Read(clockid_t id) {
  timespec ts{};
  clock_gettime(id, &ts);
  return int64_t(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

}  // namespace

Now SystemClock::now() const { return Now{Read(CLOCK_MONOTONIC), Read(CLOCK_REALTIME)}; }

}  // namespace uwb
