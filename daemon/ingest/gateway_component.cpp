#include "daemon/ingest/gateway_component.h"

#include <nlohmann/json.hpp>

#include <chrono>

#include "daemon/http/http_router.h"

namespace uwb {
namespace {

HttpStatus ToHttp(StatusCode c) {
  switch (c) {
    case StatusCode::kOk: return HttpStatus::ok;
    case StatusCode::kNotFound: return HttpStatus::not_found;
    case StatusCode::kAlreadyExists:
    case StatusCode::kFailedPrecondition: return HttpStatus::conflict;
    case StatusCode::kInvalidArgument:
    case StatusCode::kOutOfRange: return HttpStatus::bad_request;
    case StatusCode::kUnavailable: return HttpStatus::service_unavailable;
    default: return HttpStatus::internal_server_error;
  }
}

HttpResponse Answer(const HttpRequest& req, std::future<ControlResult> f) {
  if (f.wait_for(std::chrono::seconds(2)) != std::future_status::ready) {
    return JsonError(req, HttpStatus::service_unavailable, "gateway busy or stopped");
  }
  const ControlResult r = f.get();
  if (!r.ok()) return JsonError(req, ToHttp(r.code), r.message);
  return JsonResponse(req, HttpStatus::ok, "{\"revision\":" + std::to_string(r.revision) + "}");
}

bool ParseId(std::string_view s, uint64_t* out) {
  if (s.empty()) return false;
  char* end = nullptr;
  const std::string str(s);
  *out = std::strtoull(str.c_str(), &end, 0);
  return end != nullptr && *end == '\0';
}

}  // namespace

bool GatewayComponent::Start(DaemonContext& ctx, std::string* error) {
  GatewayOptions o;
  o.state_dir = ctx.settings.state_dir;
  o.bind = ctx.settings.bind;
  o.udp_port = ctx.settings.udp_port;
  o.enroll = ctx.settings.enroll;
  o.survey = ctx.settings.survey;
  gateway_ = std::make_unique<Gateway>(o, ctx.gateway_key, &ctx.metrics, &ctx.hub);
  if (!gateway_->Start(error)) {
    gateway_.reset();
    return false;
  }
  if (admin_routes_) AddRoutes(ctx.http_routes);
  return true;
}

void GatewayComponent::Reload(const Settings& settings, const std::vector<SettingChange>& changes) {
  (void)changes;
  if (gateway_) gateway_->SetEnrollMode(settings.enroll);
}

void GatewayComponent::Stop() {
  if (gateway_) gateway_->Stop();
}

void GatewayComponent::AddRoutes(HttpRouter& routes) {
  Gateway* g = gateway_.get();
  routes.Add(HttpVerb::get, "/v1/devices", [g](const HttpRequest& req, const RouteParams&) {
    return JsonResponse(req, HttpStatus::ok, g->DevicesJson());
  });
  routes.Add(HttpVerb::get, "/v1/anchors", [g](const HttpRequest& req, const RouteParams&) {
    return JsonResponse(req, HttpStatus::ok, g->AnchorsJson());
  });
  routes.Add(HttpVerb::get, "/v1/positions/latest", [g](const HttpRequest& req, const RouteParams&) {
    return JsonResponse(req, HttpStatus::ok, g->PositionsJson());
  });
  routes.Add(HttpVerb::post, "/v1/devices/{action}", [g](const HttpRequest& req, const RouteParams& p) {
    const std::string_view a = p.Get("action");
    const size_t colon = a.rfind(':');
    uint64_t id = 0;
    if (colon == std::string_view::npos || !ParseId(a.substr(0, colon), &id)) {
      return JsonError(req, HttpStatus::bad_request, "expected /v1/devices/{id}:approve or :reject");
    }
    const std::string_view verb = a.substr(colon + 1);
    if (verb == "reject") return Answer(req, g->RejectDevice(id));
    if (verb != "approve") return JsonError(req, HttpStatus::not_found, "unknown device action");
    std::optional<DeviceRole> role;
    if (!req.body().empty()) {
      const nlohmann::json j = nlohmann::json::parse(req.body(), nullptr, false);
      if (j.is_discarded() || !j.is_object()) return JsonError(req, HttpStatus::bad_request, "body: not JSON");
      if (j.contains("role") && j["role"].is_string()) {
        const std::string r = j["role"].get<std::string>();
        if (r == "tag") role = DeviceRole::kTag;
        else if (r == "anchor") role = DeviceRole::kAnchor;
        else return JsonError(req, HttpStatus::bad_request, "role: tag or anchor");
      }
    }
    return Answer(req, g->ApproveDevice(id, role));
  });
  routes.Add(HttpVerb::put, "/v1/anchors/{id}", [g](const HttpRequest& req, const RouteParams& p) {
    const nlohmann::json j = nlohmann::json::parse(req.body(), nullptr, false);
    if (j.is_discarded() || !j.is_object()) return JsonError(req, HttpStatus::bad_request, "body: not a JSON object");
    AnchorEdit e;
    e.id = std::string(p.Get("id"));
    try {
      if (j.contains("x")) e.x_m = j["x"].get<double>();
      if (j.contains("y")) e.y_m = j["y"].get<double>();
      if (j.contains("z")) e.z_m = j["z"].get<double>();
      if (j.contains("antenna_delay")) e.antenna_delay_ticks = j["antenna_delay"].get<uint16_t>();
      if (j.contains("device")) {
        if (j["device"].is_null()) {
          e.device_id = std::optional<uint64_t>();
        } else {
          uint64_t id = 0;
          if (!ParseId(j["device"].get<std::string>(), &id)) {
            return JsonError(req, HttpStatus::bad_request, "device: expected 0x-hex or decimal id");
          }
          e.device_id = std::optional<uint64_t>(id);
        }
      }
    } catch (const nlohmann::json::exception& ex) {
      return JsonError(req, HttpStatus::bad_request, ex.what());
    }
    return Answer(req, g->UpsertAnchor(e));
  });
  routes.Add(HttpVerb::delete_, "/v1/anchors/{id}", [g](const HttpRequest& req, const RouteParams& p) {
    return Answer(req, g->DeleteAnchor(std::string(p.Get("id"))));
  });
  routes.Add(HttpVerb::put, "/v1/site", [g](const HttpRequest& req, const RouteParams&) {
    return Answer(req, g->SetSiteSettings(req.body()));
  });
}

}  // namespace uwb
