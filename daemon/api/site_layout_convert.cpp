#include "daemon/api/site_layout_convert.h"

#include <string>

#include "daemon/store/site_layout.h"

namespace uwb {

namespace {

Vector2 Of(const api::SitePoint2& p) { return Vector2(p.x_m(), p.y_m()); }

void Set(const Vector2& v, api::SitePoint2* out) {
  out->set_x_m(v.x());
  out->set_y_m(v.y());
}

}  // namespace

Status LayoutOfSite(const api::Site& site, std::vector<SiteWall>* walls, std::vector<SiteObstacle>* obstacles) {
  // Counts first, before anything is copied (a request can carry many); ValidateSiteLayout's wording.
  if (size_t(site.walls_size()) > kMaxSiteWalls) {
    return {StatusCode::kInvalidArgument, "site.walls: " + std::to_string(site.walls_size()) + " walls, at most " +
                                              std::to_string(kMaxSiteWalls)};
  }
  if (size_t(site.obstacles_size()) > kMaxSiteObstacles) {
    return {StatusCode::kInvalidArgument, "site.obstacles: " + std::to_string(site.obstacles_size()) +
                                              " obstacles, at most " + std::to_string(kMaxSiteObstacles)};
  }
  std::vector<SiteWall> w;
  w.reserve(size_t(site.walls_size()));
  for (int i = 0; i < site.walls_size(); ++i) {
    const api::SiteWall& in = site.walls(i);
    const std::string at = "site.walls[" + std::to_string(i) + "]";
    if (!in.has_from()) return {StatusCode::kInvalidArgument, at + ".from: required"};
    if (!in.has_to()) return {StatusCode::kInvalidArgument, at + ".to: required"};
    SiteWall out;
    out.from = Of(in.from());
    out.to = Of(in.to());
    if (in.has_height_m()) out.height_m = in.height_m().value();
    if (in.has_attenuation_db()) out.attenuation_db = in.attenuation_db().value();
    w.push_back(out);
  }
  std::vector<SiteObstacle> o;
  o.reserve(size_t(site.obstacles_size()));
  for (int i = 0; i < site.obstacles_size(); ++i) {
    const api::SiteObstacle& in = site.obstacles(i);
    if (in.footprint_size() > 16) {  // SiteRf's rule, before copying them
      return {StatusCode::kInvalidArgument, "site.obstacles[" + std::to_string(i) +
                                                "]: footprint needs 3..16 vertices, got " +
                                                std::to_string(in.footprint_size())};
    }
    SiteObstacle out;
    for (const api::SitePoint2& v : in.footprint()) out.footprint.push_back(Of(v));
    if (in.has_z_min_m()) out.z_min_m = in.z_min_m().value();
    if (in.has_z_max_m()) out.z_max_m = in.z_max_m().value();
    if (in.has_attenuation_db()) out.attenuation_db = in.attenuation_db().value();
    out.name = in.name();
    o.push_back(std::move(out));
  }
  if (Status s = ValidateSiteLayout(w, o); !s.ok()) return s;
  *walls = std::move(w);
  *obstacles = std::move(o);
  return Status::Ok();
}

void LayoutToSite(const SiteFields& f, api::Site* out) {
  out->clear_walls();
  out->clear_obstacles();
  for (const SiteWall& w : f.walls) {
    api::SiteWall* p = out->add_walls();
    Set(w.from, p->mutable_from());
    Set(w.to, p->mutable_to());
    p->mutable_height_m()->set_value(w.height_m);
    p->mutable_attenuation_db()->set_value(w.attenuation_db);
  }
  for (const SiteObstacle& o : f.obstacles) {
    api::SiteObstacle* p = out->add_obstacles();
    for (const Vector2& v : o.footprint) Set(v, p->add_footprint());
    p->mutable_z_min_m()->set_value(o.z_min_m);
    p->mutable_z_max_m()->set_value(o.z_max_m);
    p->mutable_attenuation_db()->set_value(o.attenuation_db);
    p->set_name(o.name);
  }
}

}  // namespace uwb
