// The site's radio layout (walls, obstacles) between the API (sites.proto Site.walls / obstacles)
// and the store's SiteFields; SiteRfFromFields (daemon/store/site_layout.h) makes the planner's
// SiteRf of those. Absent wrapper values take the documented defaults (wall 3 m high, 6 dB;
// obstacle z 0..3 m, 10 dB). Site frame, metres, dB. Pure functions; thread-safe.
#pragma once

#include <vector>

#include "core/common/status.h"
#include "daemon/store/store_types.h"
#include "uwb/v1/sites.pb.h"

namespace uwb {

namespace api = ::uwb::v1::api;

// site.walls / site.obstacles -> the store's types, defaults filled in and validated
// (ValidateSiteLayout): kInvalidArgument naming the field, e.g. "site.walls[2].from: required",
// "site.obstacles[0]: footprint needs 3..16 vertices, got 2". *walls / *obstacles are written only on success.
Status LayoutOfSite(const api::Site& site, std::vector<SiteWall>* walls, std::vector<SiteObstacle>* obstacles);

// The stored layout into `out` (every value written, defaults resolved).
void LayoutToSite(const SiteFields& fields, api::Site* out);

}  // namespace uwb
