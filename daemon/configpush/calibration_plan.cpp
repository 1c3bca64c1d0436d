#include "daemon/configpush/calibration_plan.h"

#include <algorithm>
#include <string>

#include "firmware/app/board_config.h"
#include "firmware/app/tdma.h"

namespace uwb {
namespace {

Status Invalid(std::string m) { return Status(StatusCode::kInvalidArgument, std::move(m)); }

// Tables of more than 24 anchors (multi-part pushes) name the initiators in initiator_bits (bit j
// % 8 of byte j / 8 = anchors[j], ceil(n / 8) bytes), smaller ones in initiator_mask.
void SetInitiators(uint64_t bits, int n, v1::CalibrationPlan* p) {
  if (size_t(n) <= kMaxMaskAnchors) {
    p->set_initiator_mask(uint32_t(bits));
    return;
  }
  std::string bytes(size_t(n + 7) / 8, '\0');
  for (size_t b = 0; b < bytes.size(); ++b) bytes[b] = char(uint8_t(bits >> (8 * b)));
  p->set_initiator_bits(std::move(bytes));
}

constexpr uint64_t kMaxSuperframeUs = 10'000'000;

uint64_t RoundUpMs(uint64_t us) { return (us + 999) / 1000 * 1000; }

}  // namespace

Result<CalibrationPlanInfo> AddCalibrationPlan(const CalibrationPlanRequest& r, v1::ConfigPush* push,
                                               SchedulerFrame* frame) {
  const int n = push->anchors_size();
  if (n < 3) return Invalid("calibration needs at least 3 anchors in the config, it has " + std::to_string(n));
  if (r.rounds < 1 || r.rounds > kMaxCalibrationRounds) return Invalid("rounds: outside 1 .. 1000");
  const bool per_tag = push->schedule().frame_divider() > 0;
  if (per_tag && frame == nullptr) {
    return Invalid("calibration under per-tag scheduling needs the scheduler frame (BuildSiteConfig frame_out)");
  }
  uint64_t mask = 0;
  for (uint16_t a : r.initiators) {
    int j = 0;
    while (j < n && push->anchors(j).id() != a) ++j;
    if (j == n) return Invalid("anchor " + std::to_string(a) + " is not in the config's anchor table");
    mask |= uint64_t{1} << j;
  }
  if (r.initiators.empty()) mask = n >= 64 ? ~uint64_t{0} : (uint64_t{1} << n) - 1u;
  CalibrationPlanInfo info;
  info.initiators = uint32_t(__builtin_popcountll(mask));
  const size_t peers = std::min<size_t>(size_t(n - 1), kMaxPollAnchors);
  const uint32_t exchange = ExchangeDurationUs(RangingMethod::kDsTwr, TwrTiming{}, peers) + r.guard_us;
  info.slot_length_us = (exchange + 99) / 100 * 100;
  info.peers_per_slot = uint32_t(MaxAnchorsForSlot(RangingMethod::kDsTwr, TwrTiming{}, info.slot_length_us));
  const uint32_t passes = (uint32_t(n - 1) + info.peers_per_slot - 1) / info.peers_per_slot;
  info.slots_per_initiator = r.rounds * passes;
  const v1::RangingSchedule& s = push->schedule();
  info.original_superframe_us = s.superframe_period_us();
  const uint64_t window = uint64_t{info.initiators} * info.slot_length_us;
  uint64_t period = s.superframe_period_us();
  SchedulerFrame f;
  if (!per_tag) {
    info.first_slot_start_us = s.slot_count() * s.slot_length_us();
    const uint64_t need = uint64_t{info.first_slot_start_us} + window;
    if (need > period) period = RoundUpMs(need);
  } else {
    // Per-tag: the frame's slots are [discovery (reserved_slots) | the planner's tag slots]. Either
    // the calibration window takes the end of the superframe (the tag slots that overlap it are
    // taken from the planner for the run), or the superframe is stretched by the window (every tag
    // slot kept, each tag's rate at most 1 / superframe): whichever serves the tags' demand more
    // (see the header).
    f = *frame;
    const uint32_t slot = std::max<uint32_t>(f.slot_length_us, 1);
    info.tag_slots_normal = f.slot_count > f.reserved_slots ? f.slot_count - f.reserved_slots : 0;
    const uint64_t before = window < period ? (period - window) / slot : 0;
    const uint32_t cut = uint32_t(std::min<uint64_t>(f.slot_count, before));
    const uint64_t stretched = RoundUpMs(uint64_t{f.slot_count} * slot + window);
    const auto served = [&](uint32_t slots, uint64_t superframe_us) {
      if (slots <= f.reserved_slots) return 0.0;
      const double capacity = double(slots - f.reserved_slots) * 1e6 / double(superframe_us);
      const double per_tag = std::min(f.moving_hz, 1e6 / double(superframe_us));
      return std::min(capacity, double(std::max<uint32_t>(r.tags, 1)) * per_tag);
    };
    uint32_t kept = cut;
    if (served(f.slot_count, stretched) > served(cut, period)) {
      kept = f.slot_count;
      period = stretched;
    }
    info.first_slot_start_us = kept * slot;
    f.slot_count = kept;
    info.tag_slots = kept > f.reserved_slots ? kept - f.reserved_slots : 0;
  }
  if (period > kMaxSuperframeUs) {
    return Invalid("calibration: " + std::to_string(info.initiators) + " slots of " +
                   std::to_string(info.slot_length_us) + " us after the tags' slots exceed the 10 s superframe");
  }
  info.superframe_period_us = uint32_t(period);
  info.ranging_s = double(info.slots_per_initiator) * double(period) * 1e-6;
  v1::RangingSchedule* sch = push->mutable_schedule();
  sch->set_superframe_period_us(info.superframe_period_us);
  if (per_tag) {
    // The discovery layout's slots end where the calibration window starts.
    const uint32_t d = std::max<uint32_t>(sch->slot_length_us(), 1);
    sch->set_slot_count(std::max<uint32_t>(1, info.first_slot_start_us / d));
    f.superframe_period_us = info.superframe_period_us;
    *frame = f;
  }
  v1::CalibrationPlan* p = push->mutable_calibration();
  p->set_run_id(r.run_id);
  p->set_rounds(r.rounds);
  p->set_first_slot_start_us(info.first_slot_start_us);
  p->set_slot_length_us(info.slot_length_us);
  SetInitiators(mask, n, p);
  return info;
}

}  // namespace uwb
