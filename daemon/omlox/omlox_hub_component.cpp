#include "daemon/omlox/omlox_hub_component.h"

#include <spdlog/spdlog.h>

#include <fstream>
#include <string>

namespace uwb {

Status OmloxHubPushOptionsFromSettings(const Settings& s, OmloxHubPushOptions* out) {
  OmloxHubPushOptions o;
  o.url = s.omlox_hub_url;
  if (Result<OmloxHubUrl> u = ParseOmloxHubUrl(o.url); !u.ok()) {
    return Status(StatusCode::kInvalidArgument, std::string("omlox_hub_url: ") + u.status().message());
  } else if (!u->tls && !s.omlox_hub_ca_file.empty()) {
    return Status(StatusCode::kInvalidArgument, "omlox_hub_ca_file is set but omlox_hub_url '" + o.url +
                                                    "' is not https://");
  }
  if (!s.omlox_hub_token_file.empty()) {
    std::ifstream in(s.omlox_hub_token_file);
    if (!in) return Status(StatusCode::kNotFound, "omlox_hub_token_file: cannot read '" + s.omlox_hub_token_file + "'");
    std::getline(in, o.token);
    if (!o.token.empty() && o.token.back() == '\r') o.token.pop_back();
    if (o.token.empty()) {
      return Status(StatusCode::kInvalidArgument, "omlox_hub_token_file: '" + s.omlox_hub_token_file +
                                                      "' has an empty first line");
    }
  }
  o.ca_file = s.omlox_hub_ca_file;
  o.zone_id = s.site_id;
  o.interval = std::chrono::milliseconds(s.omlox_hub_interval_ms);
  *out = std::move(o);
  return Status::Ok();
}

Status OmloxHubComponent::Start(DaemonContext& ctx) {
  if (ctx.settings.omlox_hub_url.empty()) return Status::Ok();
  OmloxHubPushOptions options;
  if (Status st = OmloxHubPushOptionsFromSettings(ctx.settings, &options); !st.ok()) return st;
  push_ = std::make_shared<OmloxHubPush>(options, &ctx.hub, &ctx.metrics);
  if (Status st = push_->Start(); !st.ok()) return st;
  std::weak_ptr<OmloxHubPush> weak = push_;
  ctx.add_health_section("omlox_hub", [weak] {
    auto p = weak.lock();
    return p ? p->HealthJson() : std::string("{\"state\":\"stopped\"}");
  });
  spdlog::info("omlox hub: pushing locations to {}/v2/providers/locations every {} ms (zone {})", options.url,
               options.interval.count(), options.zone_id);
  return Status::Ok();
}

void OmloxHubComponent::Stop() {
  if (push_) push_->Stop();
}

}  // namespace uwb
