// SitesService and AnchorsService: the site, its floor plan and the anchor survey.
#include <charconv>
#include <future>
#include <memory>
#include <optional>
#include <cstdio>

#include "daemon/api/api_services.h"
#include "daemon/api/api_util.h"
#include "daemon/api/board_id.h"
#include "daemon/api/site_layout_convert.h"
#include "core/geometry/anchor_limits.h"
#include "daemon/store/survey_csv.h"
#include "daemon/store/validation.h"

namespace uwb {

using api_util::Call;
using api_util::WaitGateway;

namespace {

void ToProto(const SiteRecord& r, api::Site* out) {
  out->set_id(r.id);
  out->set_name(r.fields.name);
  out->set_scale_px_per_m(r.fields.scale_px_per_m);
  out->set_origin_x_px(r.fields.origin_x_px);
  out->set_origin_y_px(r.fields.origin_y_px);
  out->set_rotation_rad(r.fields.rotation_rad);
  out->set_floor_plan_mime(r.floor_plan_mime.value_or(""));
  out->set_floor_plan_bytes(r.floor_plan_bytes);
  out->set_created_at_ms(r.created_at_ms);
  out->set_updated_at_ms(r.updated_at_ms);
  const SiteBounds& b = r.fields.bounds;
  if (!b.empty()) {
    api::SiteBounds* pb = out->mutable_bounds();
    for (size_t i = 0; i < b.vertex_count; ++i) {
      api::SitePoint2* v = pb->add_floor();
      v->set_x_m(b.vertices[i].x());
      v->set_y_m(b.vertices[i].y());
    }
    if (b.has_height) {
      pb->mutable_z_min_m()->set_value(b.z_min_m);
      pb->mutable_z_max_m()->set_value(b.z_max_m);
    }
  }
  LayoutToSite(r.fields, out);
}

// site.bounds -> SiteBounds, validated as the boards will take it (ValidateSiteBounds: the message
// names the field, "site.bounds.floor: edges cross each other").
grpc::Status BoundsOf(const api::SiteBounds& in, SiteBounds* out) {
  if (in.floor_size() > int(kMaxBoundsVertices)) {
    return InvalidField("site.bounds.floor", std::to_string(in.floor_size()) +
                                                 " vertices, needs 0 (no floor bounds) or 3..16");
  }
  if (in.has_z_min_m() != in.has_z_max_m()) {  // wrappers: presence
    return InvalidField(in.has_z_min_m() ? "site.bounds.z_max_m" : "site.bounds.z_min_m",
                        "required with the other end of the height range");
  }
  SiteBounds b;
  b.vertex_count = size_t(in.floor_size());
  for (int i = 0; i < in.floor_size(); ++i) b.vertices[size_t(i)] = Vector2(in.floor(i).x_m(), in.floor(i).y_m());
  b.has_height = in.has_z_min_m();
  b.z_min_m = in.z_min_m().value();
  b.z_max_m = in.z_max_m().value();
  if (const Status v = ValidateSiteBounds(b); !v.ok()) return ToGrpc(v);
  *out = b;
  return grpc::Status::OK;
}

grpc::Status SiteFieldsOf(const api::Site& s, SiteFields* f) {
  if (s.name().empty()) return InvalidField("site.name", "required");
  if (!(s.scale_px_per_m() > 0)) return InvalidField("site.scale_px_per_m", "must be > 0");
  f->name = s.name();
  f->scale_px_per_m = s.scale_px_per_m();
  f->origin_x_px = s.origin_x_px();
  f->origin_y_px = s.origin_y_px();
  f->rotation_rad = s.rotation_rad();
  if (s.has_bounds()) UWB_API_RETURN_IF_ERROR(BoundsOf(s.bounds(), &f->bounds));
  if (const Status v = LayoutOfSite(s, &f->walls, &f->obstacles); !v.ok()) return ToGrpc(v);
  return grpc::Status::OK;
}

void ToProto(const AnchorRecord& r, api::Anchor* out) {
  const AnchorFields& f = r.fields;
  out->set_id(f.id);
  out->set_site_id(f.site_id.value_or(0));
  out->set_x_m(f.x_m);
  out->set_y_m(f.y_m);
  out->set_z_m(f.z_m);
  out->set_antenna_delay_ticks(f.antenna_delay_ticks);
  out->set_device_id(f.device_id.value_or(0));
  out->set_surveyed_at_ms(f.surveyed_at_ms.value_or(0));
  out->set_method(f.method);
  out->set_notes(f.notes);
  out->set_version(r.version);
  out->set_created_at_ms(r.created_at_ms);
  out->set_updated_at_ms(r.updated_at_ms);
}

grpc::Status CheckAnchorId(const std::string& field, const std::string& id) {
  if (id.empty()) return InvalidField(field, "required");
  return grpc::Status::OK;
}

// The anchor limits every board enforces (core/geometry/anchor_limits.h), checked here so the error
// names the request's field ("x_m: beyond 10 km (|value| <= 10000 m), got 1e+308"); the Store
// checks them again.
grpc::Status CheckCoordinate(const std::string& field, double v) {
  const Status s = CheckAnchorCoordinate(v);
  return s.ok() ? grpc::Status::OK : InvalidField(field, std::string(s.message()) + ", got " + NumberForMessage(v));
}
grpc::Status CheckDelay(const std::string& field, uint64_t ticks) {
  const Status s = CheckAnchorAntennaDelay(ticks);
  return s.ok() ? grpc::Status::OK : InvalidField(field, std::string(s.message()) + ", got " + std::to_string(ticks));
}
grpc::Status CheckPosition(const std::string& prefix, double x, double y, double z) {
  UWB_API_RETURN_IF_ERROR(CheckCoordinate(prefix + "x_m", x));
  UWB_API_RETURN_IF_ERROR(CheckCoordinate(prefix + "y_m", y));
  return CheckCoordinate(prefix + "z_m", z);
}

template <typename T>
std::optional<T> NonZero(T v) {
  return v == T{} ? std::nullopt : std::optional<T>(v);
}

const Status& StatusOf(const Status& s) { return s; }
template <typename T>
const Status& StatusOf(const Result<T>& r) { return r.status(); }

// Runs a survey change `change(Store&) -> R` (R: Status or Result<T>). With a gateway it
// goes through GatewayControl::ChangeSurvey — the write, the survey reload and the new revision as
// one step, in order with every other change that affects boards — and *revision is the revision
// after it; without one (no boards) straight on the store. *out is what the store returned.
template <typename R, typename F>
grpc::Status ChangeSurvey(const ApiDeps& d, const char* what, F change, std::optional<R>* out, int64_t* revision) {
  if (d.gateway == nullptr) {
    auto [st, r] = Call<R>(d, what, std::move(change));
    UWB_API_RETURN_IF_ERROR(st);
    *out = std::move(r);
    return grpc::Status::OK;
  }
  auto result = std::make_shared<std::optional<R>>();
  auto f = d.gateway->ChangeSurvey([change = std::move(change), result](Store& s) -> Status {
    result->emplace(change(s));
    return StatusOf(**result);
  });
  // Only once the future is ready is *result ours to read (the store thread wrote it before).
  if (f.wait_for(d.timeout) != std::future_status::ready) return BackendTimeout(what);
  const grpc::Status st = WaitGateway(d, std::move(f), what, revision);
  if (!result->has_value()) return st;  // the gateway failed before the change ran
  *out = std::move(*result);
  // A failed store change is returned as the store's error (below); a failure after it (the new
  // revision) as the gateway's.
  if (!st.ok() && StatusOf(**out).ok()) return st;
  return grpc::Status::OK;
}

// Shortest text that reads back to exactly `v` ("0.81", not "0.81000000000000005").
std::string CsvNumber(double v) {
  char buf[64];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  return std::string(buf, r.ptr);
}

}  // namespace

// ---------------------------------------------------------------- sites

grpc::Status SitesServiceImpl::ListSites(grpc::ServerContext* ctx, const api::ListSitesRequest*,
                                         api::ListSitesResponse* out) {
  UWB_API_RETURN_IF_ERROR(Authorize(d_, ctx, ApiRole::kViewer, nullptr));
  auto [st, r] = Call<Result<std::vector<SiteRecord>>>(d_, "list sites", [](Store& s) { return s.ListSites(); });
  UWB_API_RETURN_IF_ERROR(st);
  if (!r->ok()) return ToGrpc(r->status());
  for (const auto& site : r->value()) ToProto(site, out->add_sites());
  return grpc::Status::OK;
}

grpc::Status SitesServiceImpl::GetSite(grpc::ServerContext* ctx, const api::GetSiteRequest* req, api::Site* out) {
  UWB_API_RETURN_IF_ERROR(Authorize(d_, ctx, ApiRole::kViewer, nullptr));
  const int64_t id = req->id();
  auto [st, r] = Call<Result<SiteRecord>>(d_, "get site", [id](Store& s) { return s.GetSite(id); });
  UWB_API_RETURN_IF_ERROR(st);
  if (!r->ok()) return ToGrpc(r->status());
  ToProto(r->value(), out);
  return grpc::Status::OK;
}

grpc::Status SitesServiceImpl::CreateSite(grpc::ServerContext* ctx, const api::CreateSiteRequest* req,
                                          api::Site* out) {
  UWB_API_RETURN_IF_ERROR(Authorize(d_, ctx, ApiRole::kOperator, nullptr));
  if (!req->has_site()) return InvalidField("site", "required");
  SiteFields f;
  UWB_API_RETURN_IF_ERROR(SiteFieldsOf(req->site(), &f));
  // A survey change: the site's bounds may be the ones the boards get (ConfigPublisher).
  std::optional<Result<SiteRecord>> r;
  int64_t revision = 0;
  UWB_API_RETURN_IF_ERROR(
      ChangeSurvey(d_, "create site", [f](Store& s) { return s.CreateSite(f); }, &r, &revision));
  if (!r->ok()) return ToGrpc(r->status());
  ToProto(r->value(), out);
  return grpc::Status::OK;
}

grpc::Status SitesServiceImpl::UpdateSite(grpc::ServerContext* ctx, const api::UpdateSiteRequest* req,
                                          api::Site* out) {
  UWB_API_RETURN_IF_ERROR(Authorize(d_, ctx, ApiRole::kOperator, nullptr));
  if (!req->has_site()) return InvalidField("site", "required");
  // Repeated fields have no presence: walls/obstacles sent without their replace flag would be
  // silently ignored, so they are refused.
  if (!req->replace_walls() && req->site().walls_size() > 0) {
    return InvalidField("site.walls", "given without replace_walls=true (UpdateSite keeps the stored walls unless asked)");
  }
  if (!req->replace_obstacles() && req->site().obstacles_size() > 0) {
    return InvalidField("site.obstacles",
                        "given without replace_obstacles=true (UpdateSite keeps the stored obstacles unless asked)");
  }
  SiteFields f;
  UWB_API_RETURN_IF_ERROR(SiteFieldsOf(req->site(), &f));
  const int64_t id = req->id();
  const BoundsUpdate bounds = req->site().has_bounds() ? BoundsUpdate::kReplace : BoundsUpdate::kKeep;
  const LayoutUpdate layout{req->replace_walls(), req->replace_obstacles()};
  std::optional<Result<SiteRecord>> r;
  int64_t revision = 0;
  UWB_API_RETURN_IF_ERROR(ChangeSurvey(
      d_, "update site", [id, f, bounds, layout](Store& s) { return s.UpdateSite(id, f, bounds, layout); }, &r,
      &revision));
  if (!r->ok()) return ToGrpc(r->status());
  ToProto(r->value(), out);
  return grpc::Status::OK;
}

grpc::Status SitesServiceImpl::DeleteSite(grpc::ServerContext* ctx, const api::DeleteSiteRequest* req,
                                          google::protobuf::Empty*) {
  UWB_API_RETURN_IF_ERROR(Authorize(d_, ctx, ApiRole::kOperator, nullptr));
  const int64_t id = req->id();
  std::optional<Status> r;
  int64_t revision = 0;
  UWB_API_RETURN_IF_ERROR(ChangeSurvey(d_, "delete site", [id](Store& s) { return s.DeleteSite(id); }, &r, &revision));
  return ToGrpc(*r);
}

grpc::Status SitesServiceImpl::SetFloorPlan(grpc::ServerContext* ctx, const api::FloorPlan* req, api::Site* out) {
  UWB_API_RETURN_IF_ERROR(Authorize(d_, ctx, ApiRole::kOperator, nullptr));
  if (req->mime().empty()) return InvalidField("mime", "required");
  if (req->image().empty()) return InvalidField("image", "required");
  FloorPlan plan{req->mime(), std::vector<uint8_t>(req->image().begin(), req->image().end())};
  const int64_t id = req->site_id();
  auto [st, r] = Call<Result<SiteRecord>>(d_, "set floor plan", [id, plan](Store& s) -> Result<SiteRecord> {
    if (Status set = s.SetFloorPlan(id, plan); !set.ok()) return set;
    return s.GetSite(id);
  });
  UWB_API_RETURN_IF_ERROR(st);
  if (!r->ok()) return ToGrpc(r->status());
  ToProto(r->value(), out);
  return grpc::Status::OK;
}

grpc::Status SitesServiceImpl::GetFloorPlan(grpc::ServerContext* ctx, const api::GetFloorPlanRequest* req,
                                            api::FloorPlan* out) {
  UWB_API_RETURN_IF_ERROR(Authorize(d_, ctx, ApiRole::kViewer, nullptr));
  const int64_t id = req->site_id();
  auto [st, r] = Call<Result<FloorPlan>>(d_, "get floor plan", [id](Store& s) { return s.GetFloorPlan(id); });
  UWB_API_RETURN_IF_ERROR(st);
  if (!r->ok()) return ToGrpc(r->status());
  out->set_site_id(id);
  out->set_mime(r->value().mime);
  out->set_image(std::string(r->value().bytes.begin(), r->value().bytes.end()));
  return grpc::Status::OK;
}

// ---------------------------------------------------------------- anchors

grpc::Status AnchorsServiceImpl::ListAnchors(grpc::ServerContext* ctx, const api::ListAnchorsRequest*,
                                             api::ListAnchorsResponse* out) {
  UWB_API_RETURN_IF_ERROR(Authorize(d_, ctx, ApiRole::kViewer, nullptr));
  auto [st, r] =
      Call<Result<std::vector<AnchorRecord>>>(d_, "list anchors", [](Store& s) { return s.ListAnchors(); });
  UWB_API_RETURN_IF_ERROR(st);
  if (!r->ok()) return ToGrpc(r->status());
  for (const auto& a : r->value()) ToProto(a, out->add_anchors());
  return grpc::Status::OK;
}

grpc::Status AnchorsServiceImpl::GetAnchor(grpc::ServerContext* ctx, const api::GetAnchorRequest* req,
                                           api::Anchor* out) {
  UWB_API_RETURN_IF_ERROR(Authorize(d_, ctx, ApiRole::kViewer, nullptr));
  UWB_API_RETURN_IF_ERROR(CheckAnchorId("id", req->id()));
  const std::string id = req->id();
  auto [st, r] = Call<Result<AnchorRecord>>(d_, "get anchor", [id](Store& s) { return s.GetAnchor(id); });
  UWB_API_RETURN_IF_ERROR(st);
  if (!r->ok()) return ToGrpc(r->status());
  ToProto(r->value(), out);
  return grpc::Status::OK;
}

grpc::Status AnchorsServiceImpl::CreateAnchor(grpc::ServerContext* ctx, const api::CreateAnchorRequest* req,
                                              api::AnchorResponse* out) {
  std::string who;
  UWB_API_RETURN_IF_ERROR(Authorize(d_, ctx, ApiRole::kOperator, &who));
  if (!req->has_anchor()) return InvalidField("anchor", "required");
  const api::Anchor& a = req->anchor();
  UWB_API_RETURN_IF_ERROR(CheckAnchorId("anchor.id", a.id()));
  UWB_API_RETURN_IF_ERROR(CheckPosition("anchor.", a.x_m(), a.y_m(), a.z_m()));
  UWB_API_RETURN_IF_ERROR(CheckDelay("anchor.antenna_delay_ticks", a.antenna_delay_ticks()));
  AnchorFields f;
  f.id = a.id();
  f.site_id = NonZero(a.site_id());
  f.x_m = a.x_m();
  f.y_m = a.y_m();
  f.z_m = a.z_m();
  if (a.antenna_delay_ticks() != 0) f.antenna_delay_ticks = static_cast<uint16_t>(a.antenna_delay_ticks());
  f.device_id = NonZero(a.device_id());
  f.surveyed_at_ms = NonZero(a.surveyed_at_ms());
  f.method = a.method().empty() ? "api" : a.method();
  f.notes = a.notes();
  std::optional<Result<AnchorRecord>> r;
  int64_t revision = 0;
  UWB_API_RETURN_IF_ERROR(ChangeSurvey(d_, "add anchor", [f, who](Store& s) { return s.AddAnchor(f, who); }, &r,
                                       &revision));
  if (!r->ok()) return ToGrpc(r->status());
  ToProto(r->value(), out->mutable_anchor());
  out->set_config_revision(revision);
  return grpc::Status::OK;
}

grpc::Status AnchorsServiceImpl::UpdateAnchor(grpc::ServerContext* ctx, const api::UpdateAnchorRequest* req,
                                              api::AnchorResponse* out) {
  std::string who;
  UWB_API_RETURN_IF_ERROR(Authorize(d_, ctx, ApiRole::kOperator, &who));
  UWB_API_RETURN_IF_ERROR(CheckAnchorId("id", req->id()));
  const std::string id = req->id();
  AnchorPatch board;  // what the boards see
  AnchorPatch extra;  // bookkeeping only
  if (req->has_x_m()) UWB_API_RETURN_IF_ERROR(CheckCoordinate("x_m", req->x_m().value()));
  if (req->has_y_m()) UWB_API_RETURN_IF_ERROR(CheckCoordinate("y_m", req->y_m().value()));
  if (req->has_z_m()) UWB_API_RETURN_IF_ERROR(CheckCoordinate("z_m", req->z_m().value()));
  if (req->has_x_m()) board.x_m = req->x_m().value();
  if (req->has_y_m()) board.y_m = req->y_m().value();
  if (req->has_z_m()) board.z_m = req->z_m().value();
  if (req->has_antenna_delay_ticks()) {
    UWB_API_RETURN_IF_ERROR(CheckDelay("antenna_delay_ticks", req->antenna_delay_ticks().value()));
    board.antenna_delay_ticks = static_cast<uint16_t>(req->antenna_delay_ticks().value());
  }
  if (req->has_device_id()) board.device_id = NonZero(req->device_id().value());
  if (req->has_site_id()) extra.site_id = NonZero(req->site_id().value());
  if (req->has_surveyed_at_ms()) extra.surveyed_at_ms = NonZero(req->surveyed_at_ms().value());
  if (req->has_method()) extra.method = req->method().value();
  if (req->has_notes()) extra.notes = req->notes().value();
  const std::optional<int64_t> expected = NonZero(req->expected_version());
  const bool board_change = board.x_m || board.y_m || board.z_m || board.antenna_delay_ticks || board.device_id;

  AnchorPatch all = extra;
  all.x_m = board.x_m;
  all.y_m = board.y_m;
  all.z_m = board.z_m;
  all.antenna_delay_ticks = board.antenna_delay_ticks;
  all.device_id = board.device_id;
  auto update = [id, all, who, expected](Store& s) { return s.UpdateAnchor(id, all, who, expected); };
  std::optional<Result<AnchorRecord>> r;
  int64_t revision = 0;
  if (board_change) {
    UWB_API_RETURN_IF_ERROR(ChangeSurvey(d_, "update anchor", update, &r, &revision));
  } else {  // bookkeeping only (site, notes, method): nothing a board sees
    auto [st, rr] = Call<Result<AnchorRecord>>(d_, "update anchor", update);
    UWB_API_RETURN_IF_ERROR(st);
    r = std::move(rr);
  }
  if (!r->ok()) return ToGrpc(r->status());
  ToProto(r->value(), out->mutable_anchor());
  out->set_config_revision(revision);
  return grpc::Status::OK;
}

grpc::Status AnchorsServiceImpl::DeleteAnchor(grpc::ServerContext* ctx, const api::DeleteAnchorRequest* req,
                                              google::protobuf::Empty*) {
  std::string who;
  UWB_API_RETURN_IF_ERROR(Authorize(d_, ctx, ApiRole::kOperator, &who));
  UWB_API_RETURN_IF_ERROR(CheckAnchorId("id", req->id()));
  const std::string id = req->id();
  const std::optional<int64_t> expected = NonZero(req->expected_version());
  std::optional<Status> r;
  UWB_API_RETURN_IF_ERROR(ChangeSurvey(
      d_, "delete anchor", [id, who, expected](Store& s) { return s.DeleteAnchor(id, who, expected); }, &r, nullptr));
  return ToGrpc(*r);
}

grpc::Status AnchorsServiceImpl::ImportAnchors(grpc::ServerContext* ctx, const api::ImportAnchorsRequest* req,
                                               api::ImportAnchorsResponse* out) {
  std::string who;
  UWB_API_RETURN_IF_ERROR(Authorize(d_, ctx, ApiRole::kOperator, &who));
  if (req->rows_size() > 0 && !req->csv().empty()) return InvalidField("csv", "give either rows or csv, not both");
  std::vector<SurveyRow> rows;
  if (!req->csv().empty()) {
    auto parsed = ParseSurveyCsv("csv", req->csv());
    if (!parsed.ok()) return ToGrpc(parsed.status());
    rows = std::move(parsed.value());
  } else {
    int line = 0;
    for (const auto& r : req->rows()) {
      ++line;
      if (r.id().empty()) return InvalidField("rows[" + std::to_string(line - 1) + "].id", "required");
      const std::string row_field = "rows[" + std::to_string(line - 1) + "].";
      UWB_API_RETURN_IF_ERROR(CheckPosition(row_field, r.x_m(), r.y_m(), r.z_m()));
      UWB_API_RETURN_IF_ERROR(CheckDelay(row_field + "antenna_delay_ticks", r.antenna_delay_ticks()));
      SurveyRow row;
      row.id = r.id();
      row.x_m = r.x_m();
      row.y_m = r.y_m();
      row.z_m = r.z_m();
      if (r.antenna_delay_ticks() != 0) row.antenna_delay_ticks = static_cast<uint16_t>(r.antenna_delay_ticks());
      row.device_id = NonZero(r.device_id());
      row.line = line;
      rows.push_back(std::move(row));
    }
  }
  if (rows.empty()) return InvalidField("rows", "no anchors to import");
  std::optional<Result<SurveyImportReport>> r;
  UWB_API_RETURN_IF_ERROR(ChangeSurvey(
      d_, "import anchors",
      [rows, who](Store& s) { return s.ImportSurvey(rows, SurveyImportMode::kAddMissingOnly, who, "api import"); },
      &r, nullptr));
  if (!r->ok()) return ToGrpc(r->status());
  for (const auto& id : r->value().added) out->add_added(id);
  for (const auto& id : r->value().kept_existing) out->add_kept_existing(id);
  return grpc::Status::OK;
}

grpc::Status AnchorsServiceImpl::ExportAnchors(grpc::ServerContext* ctx, const api::ExportAnchorsRequest*,
                                               api::ExportAnchorsResponse* out) {
  UWB_API_RETURN_IF_ERROR(Authorize(d_, ctx, ApiRole::kViewer, nullptr));
  auto [st, r] =
      Call<Result<std::vector<AnchorRecord>>>(d_, "list anchors", [](Store& s) { return s.ListAnchors(); });
  UWB_API_RETURN_IF_ERROR(st);
  if (!r->ok()) return ToGrpc(r->status());
  std::string csv = "id,x,y,z,antenna_delay,device\n";
  for (const auto& a : r->value()) {
    const AnchorFields& f = a.fields;
    api::SurveyRow* row = out->add_rows();
    row->set_id(f.id);
    row->set_x_m(f.x_m);
    row->set_y_m(f.y_m);
    row->set_z_m(f.z_m);
    row->set_antenna_delay_ticks(f.antenna_delay_ticks);
    row->set_device_id(f.device_id.value_or(0));
    csv += f.id + "," + CsvNumber(f.x_m) + "," + CsvNumber(f.y_m) + "," + CsvNumber(f.z_m) + "," +
           std::to_string(f.antenna_delay_ticks) + "," + (f.device_id ? BoardIdText(*f.device_id) : "") + "\n";
  }
  out->set_csv(std::move(csv));
  return grpc::Status::OK;
}

grpc::Status AnchorsServiceImpl::GetAnchorHistory(grpc::ServerContext* ctx, const api::GetAnchorHistoryRequest* req,
                                                  api::GetAnchorHistoryResponse* out) {
  UWB_API_RETURN_IF_ERROR(Authorize(d_, ctx, ApiRole::kViewer, nullptr));
  UWB_API_RETURN_IF_ERROR(CheckAnchorId("id", req->id()));
  const std::string id = req->id();
  auto [st, r] = Call<Result<std::vector<AnchorHistoryEntry>>>(d_, "anchor history",
                                                                    [id](Store& s) { return s.AnchorHistory(id); });
  UWB_API_RETURN_IF_ERROR(st);
  if (!r->ok()) return ToGrpc(r->status());
  if (r->value().empty()) return grpc::Status(grpc::StatusCode::NOT_FOUND, "no anchor " + id + " (ever)");
  for (const auto& e : r->value()) {
    api::AnchorHistoryEntry* o = out->add_entries();
    o->set_seq(e.seq);
    o->set_anchor_id(e.anchor_id);
    o->set_action(HistoryActionName(e.action));
    o->set_who(e.who);
    o->set_at_ms(e.at_ms);
    o->set_changes_json(e.changes_json);
  }
  return grpc::Status::OK;
}

}  // namespace uwb
