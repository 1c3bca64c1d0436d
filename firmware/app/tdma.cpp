#include "firmware/app/tdma.h"

namespace uwb {

int64_t NextSlotStartNs(const TdmaSchedule& s, int64_t now_ns) {
  const int64_t period = int64_t{s.superframe_period_us} * 1000;
  const int64_t offset = int64_t{s.slot_index} * s.slot_length_us * 1000;
  if (period <= 0) return now_ns;
  int64_t k = (now_ns - offset) / period;
  if (now_ns - offset < 0) k = -1;
  int64_t start = k * period + offset;
  while (start < now_ns) start += period;
  return start;
}

bool InsideOwnSlot(const TdmaSchedule& s, int64_t t_ns, int64_t duration_ns) {
  const int64_t period = int64_t{s.superframe_period_us} * 1000;
  if (period <= 0 || t_ns < 0) return false;
  const int64_t offset = int64_t{s.slot_index} * s.slot_length_us * 1000;
  const int64_t in = t_ns % period - offset;
  return in >= 0 && in + duration_ns <= int64_t{s.slot_length_us} * 1000;
}

}  // namespace uwb
