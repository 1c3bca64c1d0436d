// uwbctl: command-line tool of uwb-rtls. Each subcommand lives in its own <name>_command.cpp and
// registers itself here.
#include <CLI/CLI.hpp>

#include "sdk/uwbctl/accuracy_command.h"
#include "sdk/uwbctl/api_cli.h"
#include "sdk/uwbctl/plan_command.h"
#include "sdk/uwbctl/provision_command.h"
#include "sdk/uwbctl/replay_command.h"

int main(int argc, char** argv) {
  CLI::App app{"uwbctl: uwb-rtls command-line tool"};
  app.require_subcommand(1);
  int exit_code = uwb::kExitOk;
  uwb::AddReplayCommand(app, &exit_code);
  uwb::AddAccuracyCommand(app, &exit_code);
  uwb::AddAnchorsCommand(app, &exit_code);
  uwb::AddDevicesCommand(app, &exit_code);
  uwb::AddPositionsCommand(app, &exit_code);
  uwb::AddConfigCommand(app, &exit_code);
  uwb::AddTokensCommand(app, &exit_code);
  uwb::AddCalibrateCommand(app, &exit_code);
  uwb::AddRolloutCommand(app, &exit_code);
  uwb::AddFirmwareCommand(app, &exit_code);
  uwb::AddPlanCommand(app, &exit_code);
  uwb::AddProvisionCommand(app, &exit_code);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int rc = app.exit(e);
    return rc == 0 ? uwb::kExitOk : uwb::kExitUsage;
  }
  return exit_code;
}
