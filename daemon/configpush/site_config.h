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

struct SiteSettings {
  TdmaMethod method = TdmaMethod::kOneToManyDsTwr;
  double rate_hz = 10;            // target ranging rate per tag
  float report_rate_hz = 0;       // 0 = one report per round
  uint32_t min_slot_us = 2000;
  SitePhy phy;
  FilterSettings filter;
};

// {"method":"one-to-many"|"ds-twr"|"ss-twr","rate_hz":10,"report_rate_hz":0,"min_slot_us":2000,
//  "phy":{"channel":5,"preamble_length":128,"prf_mhz":64,"data_rate":"6m8","preamble_code":9},
//  "filter":{"mode":"3d"|"fixed_height","fixed_height_m":..,"accel_noise_mps2":..,"range_sigma_m":..,
//            "gate_sigma":..,"nlos_inflate_db":..,"nlos_reject_db":..}}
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

// At most 24 anchors travel (the firmware limit); `anchors` beyond that are left out. `bounds` (the
// site's, SiteBounds::Validate()d by the store) travel as ConfigPush.bounds, rounded to float; empty
// bounds leave the field absent (no bounds).
v1::ConfigPush BuildSiteConfig(const SiteSettings& s, std::span<const ConfigAnchor> anchors, uint32_t tag_count,
                               const SiteBounds& bounds, TdmaPlan* plan_out = nullptr);
// `site` with the revision and slot index set.
v1::ConfigPush ForDevice(const v1::ConfigPush& site, uint32_t revision, uint32_t slot_index);

inline constexpr size_t kMaxPushAnchors = 24;

}  // namespace uwb
