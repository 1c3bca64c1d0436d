#include "daemon/store/site_layout.h"

#include <string>

#include "daemon/store/validation.h"

namespace uwb {

namespace {

Status Point(const std::string& field, const Vector2& p) {
  if (Status s = ValidateAnchorCoordinate(field + ".x_m", p.x()); !s.ok()) return s;
  return ValidateAnchorCoordinate(field + ".y_m", p.y());
}

}  // namespace

SiteRf SiteRfOf(const std::vector<SiteWall>& walls, const std::vector<SiteObstacle>& obstacles,
                const RfModel& model) {
  std::vector<RfWall> w;
  w.reserve(walls.size());
  for (const SiteWall& s : walls) w.push_back(RfWall{s.from.cast<double>(), s.to.cast<double>(), s.height_m, s.attenuation_db});
  std::vector<RfObstacle> o;
  o.reserve(obstacles.size());
  for (const SiteObstacle& s : obstacles) {
    RfObstacle r;
    for (const Vector2& v : s.footprint) r.footprint.push_back(v.cast<double>());
    r.z_min_m = s.z_min_m;
    r.z_max_m = s.z_max_m;
    r.attenuation_db = s.attenuation_db;
    o.push_back(std::move(r));
  }
  return SiteRf(model, std::move(w), std::move(o));
}

Status ValidateSiteLayout(const std::vector<SiteWall>& walls, const std::vector<SiteObstacle>& obstacles) {
  if (walls.size() > kMaxSiteWalls) {
    return {StatusCode::kInvalidArgument, "site.walls: " + std::to_string(walls.size()) + " walls, at most " +
                                              std::to_string(kMaxSiteWalls)};
  }
  if (obstacles.size() > kMaxSiteObstacles) {
    return {StatusCode::kInvalidArgument, "site.obstacles: " + std::to_string(obstacles.size()) +
                                              " obstacles, at most " + std::to_string(kMaxSiteObstacles)};
  }
  for (size_t i = 0; i < walls.size(); ++i) {
    const SiteWall& w = walls[i];
    const std::string at = "site.walls[" + std::to_string(i) + "]";
    if (Status s = Point(at + ".from", w.from); !s.ok()) return s;
    if (Status s = Point(at + ".to", w.to); !s.ok()) return s;
    if (Status s = ValidateAnchorCoordinate(at + ".height_m", w.height_m); !s.ok()) return s;
  }
  for (size_t i = 0; i < obstacles.size(); ++i) {
    const SiteObstacle& o = obstacles[i];
    const std::string at = "site.obstacles[" + std::to_string(i) + "]";
    for (size_t k = 0; k < o.footprint.size(); ++k) {
      if (Status s = Point(at + ".footprint[" + std::to_string(k) + "]", o.footprint[k]); !s.ok()) return s;
    }
    if (Status s = ValidateAnchorCoordinate(at + ".z_min_m", o.z_min_m); !s.ok()) return s;
    if (Status s = ValidateAnchorCoordinate(at + ".z_max_m", o.z_max_m); !s.ok()) return s;
    if (o.name.size() > kMaxObstacleNameLength) {
      return {StatusCode::kInvalidArgument, at + ".name: " + std::to_string(o.name.size()) + " bytes, at most " +
                                                std::to_string(kMaxObstacleNameLength)};
    }
  }
  // Zero length, height, footprint size, z order, attenuation: SiteRf's own rules ("walls[3]: ...").
  const Status s = SiteRfOf(walls, obstacles).Validate();
  if (!s.ok()) return {s.code(), "site." + std::string(s.message())};
  return Status::Ok();
}

Result<SiteRf> SiteRfFromFields(const SiteFields& fields, const RfModel& model) {
  if (Status s = ValidateSiteLayout(fields.walls, fields.obstacles); !s.ok()) return s;
  return SiteRfOf(fields.walls, fields.obstacles, model);
}

}  // namespace uwb
