// The radio layout of a site (walls, obstacle prisms; SiteFields::walls / obstacles): validation
// as the store and the API apply it, and conversion to the planner's SiteRf
// (daemon/scheduling/site_rf.h). Pure functions; thread-safe.
#pragma once

#include "core/common/status.h"
#include "daemon/scheduling/site_rf.h"
#include "daemon/store/store_types.h"

namespace uwb {

// At most kMaxSiteWalls walls and kMaxSiteObstacles obstacles, every coordinate and height finite
// and within 10 km, obstacle names at most 64 bytes, and SiteRf::Validate passing. kInvalidArgument
// naming the field, e.g. "site.walls[3]: zero length", "site.obstacles[0].footprint[2].x_m: not a
// finite number, got nan", "site.walls: 300 walls, at most 256".
Status ValidateSiteLayout(const std::vector<SiteWall>& walls, const std::vector<SiteObstacle>& obstacles);

// The planner's view of a site's layout, with `model` as its link budget. Does not validate:
// call ValidateSiteLayout first (the store only holds validated layouts).
SiteRf SiteRfOf(const std::vector<SiteWall>& walls, const std::vector<SiteObstacle>& obstacles,
                const RfModel& model = RfModel{});

// ValidateSiteLayout, then SiteRfOf: what ConfigPublisher / the scheduler take from a SiteRecord.
Result<SiteRf> SiteRfFromFields(const SiteFields& fields, const RfModel& model = RfModel{});

}  // namespace uwb
