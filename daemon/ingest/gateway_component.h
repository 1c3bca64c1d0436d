// GatewayComponent: runs the Gateway (gateway.h) inside uwbd's Daemon, and exposes a minimal admin
// HTTP surface that the API issue will replace with its generated gRPC/REST mapping:
//   GET    /v1/devices                      {"revision":N,"devices":[{id,state,role,short_address,
//                                            fingerprint,acked_revision,refused_revision,...}]}
//   POST   /v1/devices/{id}:approve         optional body {"role":"tag"|"anchor"}
//   POST   /v1/devices/{id}:reject
//   GET    /v1/anchors                      {"revision":N,"anchors":[{id,x,y,z,antenna_delay,device}]}
//   PUT    /v1/anchors/{id}                 body {"x":..,"y":..,"z":..,"antenna_delay":..,"device":"0x.."}
//   DELETE /v1/anchors/{id}
//   PUT    /v1/site                         body: site settings JSON (daemon/configpush/site_config.h)
//   GET    /v1/positions/latest             {"positions":[{tag,server:[x,y,z],tag_estimate,...}]}
// Device ids are 0x-prefixed hex or decimal. Mutating routes answer after the change is durable
// (200 {"revision":N}); they wait for the gateway thread for at most 2 s (503 otherwise).
// They run on the HTTP thread and block it only for that wait.
#pragma once

#include <memory>

#include "daemon/app/component.h"
#include "daemon/ingest/gateway.h"

namespace uwb {

class GatewayComponent final : public Component {
 public:
  const char* name() const override { return "gateway"; }
  bool Start(DaemonContext& ctx, std::string* error) override;
  void Reload(const Settings& settings, const std::vector<SettingChange>& changes) override;
  void Stop() override;
  // The running gateway (after Start), e.g. for the API component.
  Gateway* gateway() { return gateway_.get(); }
  // Before Start(): false leaves out the minimal admin routes above (the API component serves
  // the generated /v1 mapping instead).
  void set_admin_routes(bool on) { admin_routes_ = on; }

 private:
  void AddRoutes(HttpRouter& routes);
  std::unique_ptr<Gateway> gateway_;
  bool admin_routes_ = true;
};

}  // namespace uwb
