// Store: sites and their floor plans.
#include <string_view>

#include <nlohmann/json.hpp>
#include <spdlog/spdlog.h>

#include "daemon/store/site_layout.h"
#include "daemon/store/sqlite_db.h"
#include "daemon/store/store.h"
#include "daemon/store/store_internal.h"
#include "daemon/store/validation.h"

namespace uwb {

using store_internal::Guard;

namespace {

constexpr const char* kSelectSite =
    "SELECT id, name, scale_px_per_m, origin_x_px, origin_y_px, rotation_rad, floor_plan_mime,"
    " coalesce(length(floor_plan), 0), created_at_ms, updated_at_ms, bounds_json, walls_json,"
    " obstacles_json FROM sites";

// bounds_json: {"floor":[[x_m,y_m],...],"z_min_m":..,"z_max_m":..} (floor and z optional);
// NULL for no bounds.
std::optional<std::string> BoundsToJson(const SiteBounds& b) {
  if (b.empty()) return std::nullopt;
  nlohmann::json j = nlohmann::json::object();
  if (b.has_floor()) {
    nlohmann::json floor = nlohmann::json::array();
    for (size_t i = 0; i < b.vertex_count; ++i) floor.push_back({b.vertices[i].x(), b.vertices[i].y()});
    j["floor"] = std::move(floor);
  }
  if (b.has_height) {
    j["z_min_m"] = b.z_min_m;
    j["z_max_m"] = b.z_max_m;
  }
  return j.dump();
}

// A stored value that does not read back as valid bounds (edited by hand) counts as no bounds:
// bounds must never block positioning by accident.
SiteBounds BoundsFromJson(int64_t site_id, const std::string& text) {
  SiteBounds b;
  const nlohmann::json j = nlohmann::json::parse(text, nullptr, /*allow_exceptions=*/false);
  bool ok = j.is_object();
  if (ok && j.contains("floor")) {
    const nlohmann::json& floor = j["floor"];
    ok = floor.is_array() && floor.size() <= kMaxBoundsVertices;
    for (size_t i = 0; ok && i < floor.size(); ++i) {
      const nlohmann::json& v = floor[i];
      ok = v.is_array() && v.size() == 2 && v[0].is_number() && v[1].is_number();
      if (ok) b.vertices[i] = Vector2(v[0].get<double>(), v[1].get<double>());
    }
    if (ok) b.vertex_count = floor.size();
  }
  if (ok && (j.contains("z_min_m") || j.contains("z_max_m"))) {
    ok = j.contains("z_min_m") && j.contains("z_max_m") && j["z_min_m"].is_number() && j["z_max_m"].is_number();
    if (ok) {
      b.has_height = true;
      b.z_min_m = j["z_min_m"].get<double>();
      b.z_max_m = j["z_max_m"].get<double>();
    }
  }
  if (ok && !ValidateSiteBounds(b).ok()) ok = false;
  if (!ok) {
    spdlog::warn("site {}: stored bounds {} are not valid; the site has no bounds", site_id, QuoteForMessage(text));
    return SiteBounds{};
  }
  return b;
}

// walls_json: [{"from":[x_m,y_m],"to":[x_m,y_m],"height_m":..,"attenuation_db":..},...]
// obstacles_json: [{"footprint":[[x_m,y_m],...],"z_min_m":..,"z_max_m":..,"attenuation_db":..,
// "name":".."},...]; every member written, NULL (or an empty list) for none.
std::optional<std::string> WallsToJson(const std::vector<SiteWall>& walls) {
  if (walls.empty()) return std::nullopt;
  nlohmann::json j = nlohmann::json::array();
  for (const SiteWall& w : walls) {
    j.push_back({{"from", {w.from.x(), w.from.y()}},
                 {"to", {w.to.x(), w.to.y()}},
                 {"height_m", w.height_m},
                 {"attenuation_db", w.attenuation_db}});
  }
  return j.dump();
}

std::optional<std::string> ObstaclesToJson(const std::vector<SiteObstacle>& obstacles) {
  if (obstacles.empty()) return std::nullopt;
  nlohmann::json j = nlohmann::json::array();
  for (const SiteObstacle& o : obstacles) {
    nlohmann::json fp = nlohmann::json::array();
    for (const Vector2& v : o.footprint) fp.push_back({v.x(), v.y()});
    j.push_back({{"footprint", std::move(fp)},
                 {"z_min_m", o.z_min_m},
                 {"z_max_m", o.z_max_m},
                 {"attenuation_db", o.attenuation_db},
                 {"name", o.name}});
  }
  return j.dump();
}

bool PointOf(const nlohmann::json& v, Vector2* out) {
  if (!v.is_array() || v.size() != 2 || !v[0].is_number() || !v[1].is_number()) return false;
  *out = Vector2(v[0].get<double>(), v[1].get<double>());
  return true;
}

bool NumberOf(const nlohmann::json& j, const char* key, double* out) {
  if (!j.contains(key) || !j[key].is_number()) return false;
  *out = j[key].get<double>();
  return true;
}

// A stored layout that does not read back valid (edited by hand) reads as none, with a warning,
// like bounds: the site stays usable and the operator sees the problem in the log.
void LayoutFromJson(int64_t site_id, const std::optional<std::string>& walls_text,
                    const std::optional<std::string>& obstacles_text, SiteFields* f) {
  std::vector<SiteWall> walls;
  bool ok = true;
  if (walls_text) {
    const nlohmann::json j = nlohmann::json::parse(*walls_text, nullptr, /*allow_exceptions=*/false);
    ok = j.is_array() && j.size() <= kMaxSiteWalls;
    for (size_t i = 0; ok && i < j.size(); ++i) {
      SiteWall w;
      ok = j[i].is_object() && j[i].contains("from") && j[i].contains("to") && PointOf(j[i]["from"], &w.from) &&
           PointOf(j[i]["to"], &w.to) && NumberOf(j[i], "height_m", &w.height_m) &&
           NumberOf(j[i], "attenuation_db", &w.attenuation_db);
      walls.push_back(w);
    }
    if (!ok) {
      spdlog::warn("site {}: stored walls {} are not valid; the site has no walls", site_id,
                   QuoteForMessage(*walls_text));
      walls.clear();
    }
  }
  std::vector<SiteObstacle> obstacles;
  ok = true;
  if (obstacles_text) {
    const nlohmann::json j = nlohmann::json::parse(*obstacles_text, nullptr, /*allow_exceptions=*/false);
    ok = j.is_array() && j.size() <= kMaxSiteObstacles;
    for (size_t i = 0; ok && i < j.size(); ++i) {
      SiteObstacle o;
      ok = j[i].is_object() && j[i].contains("footprint") && j[i]["footprint"].is_array() &&
           j[i]["footprint"].size() <= 16 && NumberOf(j[i], "z_min_m", &o.z_min_m) &&
           NumberOf(j[i], "z_max_m", &o.z_max_m) && NumberOf(j[i], "attenuation_db", &o.attenuation_db);
      for (size_t k = 0; ok && k < j[i]["footprint"].size(); ++k) {
        Vector2 v;
        ok = PointOf(j[i]["footprint"][k], &v);
        o.footprint.push_back(v);
      }
      if (ok && j[i].contains("name")) {
        ok = j[i]["name"].is_string();
        if (ok) o.name = j[i]["name"].get<std::string>();
      }
      obstacles.push_back(std::move(o));
    }
    if (!ok) {
      spdlog::warn("site {}: stored obstacles {} are not valid; the site has no obstacles", site_id,
                   QuoteForMessage(*obstacles_text));
      obstacles.clear();
    }
  }
  // Each list on its own: a bad wall list does not drop good obstacles.
  if (!ValidateSiteLayout(walls, {}).ok()) {
    spdlog::warn("site {}: stored walls are not valid; the site has no walls", site_id);
    walls.clear();
  }
  if (!ValidateSiteLayout({}, obstacles).ok()) {
    spdlog::warn("site {}: stored obstacles are not valid; the site has no obstacles", site_id);
    obstacles.clear();
  }
  f->walls = std::move(walls);
  f->obstacles = std::move(obstacles);
}

SiteRecord ReadSite(const Statement& s) {
  SiteRecord r;
  r.id = s.Int(0);
  r.fields.name = s.Text(1);
  r.fields.scale_px_per_m = s.Real(2);
  r.fields.origin_x_px = s.Real(3);
  r.fields.origin_y_px = s.Real(4);
  r.fields.rotation_rad = s.Real(5);
  r.floor_plan_mime = s.OptText(6);
  r.floor_plan_bytes = s.Int(7);
  r.created_at_ms = s.Int(8);
  r.updated_at_ms = s.Int(9);
  if (const std::optional<std::string> bounds = s.OptText(10)) r.fields.bounds = BoundsFromJson(r.id, *bounds);
  LayoutFromJson(r.id, s.OptText(11), s.OptText(12), &r.fields);
  return r;
}

Status ValidateSite(const SiteFields& f) {
  if (f.name.empty() || f.name.size() > 64) {
    return {StatusCode::kInvalidArgument,
            "site name " + QuoteForMessage(f.name) + " must be 1..64 characters"};
  }
  for (auto [name, v] : {std::pair{"scale_px_per_m", f.scale_px_per_m},
                         std::pair{"origin_x_px", f.origin_x_px},
                         std::pair{"origin_y_px", f.origin_y_px},
                         std::pair{"rotation_rad", f.rotation_rad}}) {
    if (Status s = ValidateFinite(name, v); !s.ok()) {
      return {s.code(), "site " + f.name + ": " + s.message()};
    }
  }
  if (f.scale_px_per_m <= 0) {
    return {StatusCode::kInvalidArgument, "site " + f.name + ": scale_px_per_m must be > 0"};
  }
  return ValidateSiteBounds(f.bounds);
}

void BindOptText(Statement& s, int index, const std::optional<std::string>& text) {
  if (text) {
    s.Bind(index, *text);
  } else {
    s.BindNull(index);
  }
}

void BindBounds(Statement& s, int index, const SiteBounds& b) {
  if (const std::optional<std::string> json = BoundsToJson(b)) {
    s.Bind(index, *json);
  } else {
    s.BindNull(index);
  }
}

Status NoSite(int64_t id) {
  return {StatusCode::kNotFound, "site " + std::to_string(id) + " not found"};
}

bool NameTaken(Database& db, const std::string& name, int64_t except_id) {
  auto s = db.Prepare("SELECT 1 FROM sites WHERE name = ?1 AND id <> ?2");
  s->Bind(1, name);
  s->Bind(2, except_id);
  return s->Step();
}

Status NameExists(const std::string& name) {
  return {StatusCode::kAlreadyExists, "site name " + name + " already exists"};
}

}  // namespace

std::optional<SiteRecord> Store::LoadSite(int64_t site_id) {
  auto s = db_->Prepare(std::string(kSelectSite) + " WHERE id = ?1");
  s->Bind(1, site_id);
  if (!s->Step()) return std::nullopt;
  return ReadSite(*s);
}

Result<SiteRecord> Store::CreateSite(const SiteFields& f) {
  if (Status s = ValidateSite(f); !s.ok()) return s;
  if (Status s = ValidateSiteLayout(f.walls, f.obstacles); !s.ok()) return s;
  return Guard("create site " + f.name, [&]() -> Result<SiteRecord> {
    Transaction txn(*db_, Durability::kFull);
    if (NameTaken(*db_, f.name, -1)) return NameExists(f.name);
    auto s = db_->Prepare(
        "INSERT INTO sites(name, scale_px_per_m, origin_x_px, origin_y_px, rotation_rad,"
        " created_at_ms, updated_at_ms, bounds_json, walls_json, obstacles_json)"
        " VALUES(?1, ?2, ?3, ?4, ?5, ?6, ?6, ?7, ?8, ?9)");
    s->Bind(1, f.name);
    s->Bind(2, f.scale_px_per_m);
    s->Bind(3, f.origin_x_px);
    s->Bind(4, f.origin_y_px);
    s->Bind(5, f.rotation_rad);
    s->Bind(6, Now());
    BindBounds(*s, 7, f.bounds);
    BindOptText(*s, 8, WallsToJson(f.walls));
    BindOptText(*s, 9, ObstaclesToJson(f.obstacles));
    s->Run();
    std::optional<SiteRecord> r = LoadSite(db_->LastInsertRowid());
    txn.Commit();
    return std::move(*r);
  });
}

Result<SiteRecord> Store::UpdateSite(int64_t site_id, const SiteFields& f, BoundsUpdate bounds,
                                     LayoutUpdate layout) {
  if (Status s = ValidateSite(f); !s.ok()) return s;
  if (Status s = ValidateSiteLayout(layout.walls ? f.walls : std::vector<SiteWall>{},
                                    layout.obstacles ? f.obstacles : std::vector<SiteObstacle>{});
      !s.ok()) {
    return s;
  }
  return Guard("update site " + f.name, [&]() -> Result<SiteRecord> {
    Transaction txn(*db_, Durability::kFull);
    if (!LoadSite(site_id)) return NoSite(site_id);
    if (NameTaken(*db_, f.name, site_id)) return NameExists(f.name);
    auto s = db_->Prepare(
        "UPDATE sites SET name = ?2, scale_px_per_m = ?3, origin_x_px = ?4, origin_y_px = ?5,"
        " rotation_rad = ?6, updated_at_ms = ?7, bounds_json = CASE WHEN ?8 THEN ?9 ELSE bounds_json END,"
        " walls_json = CASE WHEN ?10 THEN ?11 ELSE walls_json END,"
        " obstacles_json = CASE WHEN ?12 THEN ?13 ELSE obstacles_json END WHERE id = ?1");
    s->Bind(1, site_id);
    s->Bind(2, f.name);
    s->Bind(3, f.scale_px_per_m);
    s->Bind(4, f.origin_x_px);
    s->Bind(5, f.origin_y_px);
    s->Bind(6, f.rotation_rad);
    s->Bind(7, Now());
    s->Bind(8, int64_t{bounds == BoundsUpdate::kReplace});
    BindBounds(*s, 9, f.bounds);
    s->Bind(10, int64_t{layout.walls});
    BindOptText(*s, 11, WallsToJson(f.walls));
    s->Bind(12, int64_t{layout.obstacles});
    BindOptText(*s, 13, ObstaclesToJson(f.obstacles));
    s->Run();
    std::optional<SiteRecord> r = LoadSite(site_id);
    txn.Commit();
    return std::move(*r);
  });
}

Status Store::DeleteSite(int64_t site_id) {
  return Guard("delete site " + std::to_string(site_id), [&]() -> Status {
    Transaction txn(*db_, Durability::kFull);
    auto s = db_->Prepare("DELETE FROM sites WHERE id = ?1");
    s->Bind(1, site_id);
    s->Run();
    if (db_->Changes() == 0) return NoSite(site_id);
    txn.Commit();
    return Status::Ok();
  });
}

Result<SiteRecord> Store::GetSite(int64_t site_id) {
  return Guard("get site " + std::to_string(site_id), [&]() -> Result<SiteRecord> {
    std::optional<SiteRecord> r = LoadSite(site_id);
    if (!r) return NoSite(site_id);
    return std::move(*r);
  });
}

Result<std::vector<SiteRecord>> Store::ListSites() {
  return Guard("list sites", [&]() -> Result<std::vector<SiteRecord>> {
    std::vector<SiteRecord> out;
    auto s = db_->Prepare(std::string(kSelectSite) + " ORDER BY id");
    while (s->Step()) out.push_back(ReadSite(*s));
    return out;
  });
}

Status Store::SetFloorPlan(int64_t site_id, const FloorPlan& plan) {
  constexpr std::string_view kMimes[] = {"image/png", "image/jpeg", "image/svg+xml", "image/webp"};
  bool known = false;
  for (std::string_view m : kMimes) known = known || plan.mime == m;
  if (!known) {
    return {StatusCode::kInvalidArgument,
            "floor plan mime " + QuoteForMessage(plan.mime) +
                " is not one of image/png, image/jpeg, image/svg+xml, image/webp"};
  }
  if (plan.bytes.empty() || plan.bytes.size() > kMaxFloorPlanBytes) {
    return {StatusCode::kInvalidArgument, "floor plan bytes: " + std::to_string(plan.bytes.size()) +
                                              " bytes, must be 1.." +
                                              std::to_string(kMaxFloorPlanBytes)};
  }
  return Guard("set floor plan of site " + std::to_string(site_id), [&]() -> Status {
    Transaction txn(*db_, Durability::kFull);
    auto s = db_->Prepare(
        "UPDATE sites SET floor_plan = ?2, floor_plan_mime = ?3, updated_at_ms = ?4 WHERE id = ?1");
    s->Bind(1, site_id);
    s->BindBlob(2, plan.bytes);
    s->Bind(3, plan.mime);
    s->Bind(4, Now());
    s->Run();
    if (db_->Changes() == 0) return NoSite(site_id);
    txn.Commit();
    return Status::Ok();
  });
}

Result<FloorPlan> Store::GetFloorPlan(int64_t site_id) {
  return Guard("get floor plan of site " + std::to_string(site_id), [&]() -> Result<FloorPlan> {
    auto s = db_->Prepare("SELECT floor_plan_mime, floor_plan FROM sites WHERE id = ?1");
    s->Bind(1, site_id);
    if (!s->Step()) return NoSite(site_id);
    if (s->IsNull(1)) {
      return Status(StatusCode::kNotFound,
                         "site " + std::to_string(site_id) + " has no floor plan");
    }
    return FloorPlan{s->Text(0), s->Blob(1)};
  });
}

}  // namespace uwb
