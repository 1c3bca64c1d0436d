// SiteConfig: what every board of a site is configured with, and how it becomes a ConfigPush.
//
// SiteSettings (schedule, PHY, filter) are kept in the store as the JSON setting "site" (see
// SiteSettingsToJson for the keys). The site-wide config of a revision is a ConfigPush WITHOUT
// revision and slot index (BuildSiteConfig); its serialized bytes are what the store's config
// revision holds, so "did anything change" is a byte comparison. A board's push is that plus the
// revision and, for a tag, its slot (ForDevice).
// Units: metres, microseconds, DW3000 ticks. Thread-safety: pure functions.
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "core/common/status.h"
#include "core/estimation/filter_settings.h"
#include "core/geometry/site_bounds.h"
#include "daemon/configpush/tdma_plan.h"
#include "uwb/v1/device.pb.h"

namespace uwb {

struct SitePhy {
  uint32_t channel = 5;
  uint32_t preamble_length = 128;
  bool prf_64 = true;
  bool data_rate_6m8 = true;
  uint32_t preamble_code = 9;
  v1::SfdType sfd = v1::SFD_TYPE_DW_8;
};

// Per-tag scheduling (issue 12; the decisions are daemon/core/tag_scheduler.h's). Off: the site-wide
// TDMA plan (tdma_plan.h), one slot per tag with every anchor. On: each tag ranges with its own
// anchor set in slots planned with spatial reuse, at rate_hz while moving and still_hz while still.
struct SchedulingSettings {
  bool per_tag = false;
  // Anchors per tag set, 3..8. 5: the four a 3D fix needs plus one to outvote an outlier; each
  // more costs 250 us of channel per round (tdma_plan.h), so fewer tags reach their rate.
  uint32_t max_anchors = 5;
  double still_hz = 1.0;           // rate of a tag its tracker holds still
  double floor_hz = 1.0;           // no tag below this while the channel allows
  bool capture = false;            // plan shared slots counting on the receivers' capture effect
  double motion_margin_m = 2.0;    // how far a tag may move before its slot is planned again
  // The site's measured path loss exponent (daemon/scheduling/site_rf.h RfModel): 2 is free space;
  // a high open hall is lower (signals, and interference, carry further). 1.0..4.0.
  double path_loss_exponent = 2.0;
};

// The superframe of per-tag scheduling (SchedulingSettings::per_tag):
//   superframe_period_us = 1 / rate_hz; slot_length_us = one exchange with max_anchors anchors
//   (PlanTdma); slot_count = superframe / slot; the first reserved_slots slots (enough for one
//   exchange with min(anchor table, 12) anchors: the discovery round) are the discovery slot.
struct SchedulerFrame {
  v1::RangingMethod method = v1::RANGING_METHOD_ONE_TO_MANY_DS_TWR;
  uint32_t superframe_period_us = 100000;
  uint32_t slot_length_us = 5000;
  uint32_t slot_count = 20;
  uint32_t reserved_slots = 2;
  // Frame offsets of the discovery slot (the ConfigPush frame_divider: min(tags, 100)). With more
  // tags than this some share an offset and their discovery rounds collide every time; the
  // scheduler then probes tags without a set in slots of their own (TagScheduler, "probing").
  uint32_t discovery_offsets = 100;
  float report_rate_hz = 0;
  // The scheduling settings the scheduler applies (SchedulingSettings; moving = rate_hz).
  uint32_t max_anchors = 5;
  double moving_hz = 10, still_hz = 1, floor_hz = 1;
  double motion_margin_m = 2.0;
};

struct SiteSettings {
  TdmaMethod method = TdmaMethod::kOneToManyDsTwr;
  double rate_hz = 10;            // target ranging rate per tag (per-tag scheduling: while moving)
  float report_rate_hz = 0;       // 0 = one report per round
  uint32_t min_slot_us = 2000;
  SitePhy phy;
  FilterSettings filter;
  SchedulingSettings scheduling;
};

// {"method":"one-to-many"|"ds-twr"|"ss-twr","rate_hz":10,"report_rate_hz":0,"min_slot_us":2000,
//  "phy":{"channel":5,"preamble_length":128,"prf_mhz":64,"data_rate":"6m8","preamble_code":9},
//  "filter":{"mode":"3d"|"fixed_height","fixed_height_m":..,"accel_noise_mps2":..,"range_sigma_m":..,
//            "gate_sigma":..,"nlos_inflate_db":..,"nlos_reject_db":..},
//  "scheduling":{"per_tag":false,"max_anchors":5,"still_hz":1,"floor_hz":1,"capture":false,
//                "motion_margin_m":2,"path_loss_exponent":2}}
std::string SiteSettingsToJson(const SiteSettings& s);
// Members absent from `json` keep the value in *s; *s is changed only when OK. kInvalidArgument
// naming the member on bad JSON or a bad value (also FilterSettings::Validate).
Status SiteSettingsFromJson(const std::string& json, SiteSettings* s);

struct ConfigAnchor {
  uint16_t short_address = 0;  // 1..0xFFFE
  double x_m = 0, y_m = 0, z_m = 0;
  uint16_t antenna_delay_ticks = 16385;
  float range_bias_m = 0;
};

// At most kMaxPushAnchors (64, a board's table) travel; `anchors` beyond that are left out. A push
// of more than 24 anchors travels in parts (config_parts.h). `bounds` (the
// site's, SiteBounds::Validate()d by the store) travel as ConfigPush.bounds, rounded to float; empty
// bounds leave the field absent (no bounds).
// With per-tag scheduling the push's schedule is the discovery slot (SchedulerFrame): slot_length =
// reserved_slots x slot, slot_count = superframe / that, frame_divider = min(tag_count, 100) (set
// even when 1: it marks the discovery layout); `frame_out` gets the frame.
v1::ConfigPush BuildSiteConfig(const SiteSettings& s, std::span<const ConfigAnchor> anchors, uint32_t tag_count,
                               const SiteBounds& bounds, TdmaPlan* plan_out = nullptr,
                               SchedulerFrame* frame_out = nullptr);
// `site` with the revision and the slot of tag number `slot_index` (its index among approved tags):
// site-wide plan: slot `slot_index`; discovery layout (schedule.frame_divider set): slot 0 of
// every frame_divider-th superframe, at offset slot_index % frame_divider, so that up to 100 tags
// in discovery never share a cell.
v1::ConfigPush ForDevice(const v1::ConfigPush& site, uint32_t revision, uint32_t slot_index);

inline constexpr size_t kMaxPushAnchors = 64;  // = firmware/app/board_config.h kMaxSiteAnchors

}  // namespace uwb
