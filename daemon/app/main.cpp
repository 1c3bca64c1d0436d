// uwbd: the gateway daemon. See daemon/app/daemon.h for the process life cycle and
// docs/operations.md for running it.
#include <spdlog/spdlog.h>

#include <iostream>
#include <memory>

#include "daemon/app/daemon.h"
#include "daemon/app/logging.h"
#include "daemon/app/settings.h"
#include "daemon/api/api_component.h"
#include "daemon/api/rollout_convert.h"
#include "daemon/ingest/gateway_component.h"
#include "daemon/mqtt/mqtt_component.h"

#ifndef UWBD_VERSION
#define UWBD_VERSION "0.0.0"
#endif

int main(int argc, char** argv) {
  uwb::CommandLine cli;
  const int rc = uwb::ParseCommandLine(argc, argv, &cli, std::cout, std::cerr);
  if (rc >= 0) return rc;
  uwb::Settings settings;
  if (const uwb::Status loaded = uwb::LoadSettings(cli, &settings); !loaded.ok()) {
    std::cerr << "uwbd: " << loaded.message() << "\n";
    return 2;
  }
  if (cli.print_config) {
    std::cout << uwb::SettingsToToml(settings);
    return 0;
  }
  uwb::InitLogging(settings.log_level, uwb::StdoutIsJournal());
  uwb::Daemon daemon(std::move(cli), std::move(settings));
  // Components, in start order.
  auto gateway = std::make_unique<uwb::GatewayComponent>();
  uwb::GatewayComponent* gw = gateway.get();
  gw->SetRolloutEventSink([](uwb::PositionHub& hub, const uwb::RolloutEventRecord& e) { uwb::PublishRolloutEvent(hub, e); });
  daemon.AddComponent(std::move(gateway));
  uwb::ApiBackend api;
  api.post_to_store = [gw](std::function<void(uwb::Store&)> work) { gw->gateway()->RunOnStore(std::move(work)); };
  api.gateway = [gw]() -> uwb::GatewayControl* { return gw->gateway(); };
  api.rollouts = [gw]() -> uwb::RolloutEngine* { return gw->gateway() ? gw->gateway()->rollouts() : nullptr; };
  api.firmware = [gw]() -> uwb::FirmwareRepository* { return gw->gateway() ? gw->gateway()->firmware() : nullptr; };
  api.device_ota = [gw]() -> const uwb::DeviceOtaTable* { return gw->gateway() ? gw->gateway()->device_ota() : nullptr; };
  daemon.AddComponent(std::make_unique<uwb::ApiComponent>(std::move(api)));
  // Off unless mqtt_url is set.
  daemon.AddComponent(std::make_unique<uwb::MqttComponent>(
      UWBD_VERSION, [gw](std::function<void(uwb::Store&)> work) { gw->gateway()->RunOnStore(std::move(work)); }));
  const int exit_code = daemon.Run();
  spdlog::default_logger()->flush();
  return exit_code;
}
