// Shared plumbing of uwbctl's API subcommands (anchors, devices, positions, config, tokens):
// connection flags, token lookup, output (tables for people, --json for scripts) and exit codes.
//
// Flags on every API subcommand: --server HOST:PORT (default 127.0.0.1:50051, env UWB_SERVER),
// --token TOKEN (else env UWB_TOKEN, else the file <--state-dir>/admin.token, state dir default
// ./uwbd-state), --tls, --tls-ca FILE, --json, --timeout-ms.
// Exit codes (by failure class, see docs/api.md):
//   0 ok, 1 usage, 2 bad input (INVALID_ARGUMENT / OUT_OF_RANGE or a bad local file),
//   3 output file cannot be written, 4 daemon unreachable (UNAVAILABLE / DEADLINE_EXCEEDED),
//   5 not allowed (UNAUTHENTICATED / PERMISSION_DENIED, or no token found), 6 NOT_FOUND,
//   7 conflict (ALREADY_EXISTS / FAILED_PRECONDITION / ABORTED), 8 any other server error.
#pragma once

#include <CLI/CLI.hpp>
#include <google/protobuf/message.h>
#include <grpcpp/support/status.h>

#include <iosfwd>
#include <memory>
#include <string>
#include <vector>

#include "daemon/api/board_id.h"
#include "sdk/uwbctl/replay_command.h"
#include "uwb_client/client.h"

namespace uwb {

inline constexpr int kExitUnreachable = 4;
inline constexpr int kExitDenied = 5;
inline constexpr int kExitNotFound = 6;
inline constexpr int kExitConflict = 7;
inline constexpr int kExitServer = 8;

struct ApiCliOptions {
  std::string server = "127.0.0.1:50051";
  std::string token;
  std::string state_dir = "./uwbd-state";
  bool tls = false;
  std::string tls_ca;
  bool json = false;
  int timeout_ms = 5000;
};

// Adds the flags above to `cmd`, bound to *opts (which must outlive the app).
void AddApiFlags(CLI::App* cmd, ApiCliOptions* opts);
// A client, or null with the message printed and *exit_code set (no token: kExitDenied).
std::unique_ptr<client::Client> ConnectClient(const ApiCliOptions& opts, int* exit_code);
// Prints "uwbctl: <what>: <CODE>: <message>" to stderr and returns the exit code of the status.
int ReportStatus(const std::string& what, const grpc::Status& st);
int ExitCodeOf(const grpc::Status& st);
// The message as JSON (proto field names, board ids as "0x" + 16 hex digits, as the REST API prints
// it), one document, newline-terminated.
void PrintJson(const google::protobuf::Message& m);
// A left-aligned text table with a header row.
void PrintTable(const std::vector<std::string>& header, const std::vector<std::vector<std::string>>& rows);
std::string FormatNumber(double v, int decimals = 3);
// For a uint64 option holding a board id: takes "0x" + 1..16 hex digits or decimal (board_id.h).
CLI::Validator BoardIdArg();

void AddAnchorsCommand(CLI::App& app, int* exit_code);
void AddDevicesCommand(CLI::App& app, int* exit_code);
void AddPositionsCommand(CLI::App& app, int* exit_code);
void AddConfigCommand(CLI::App& app, int* exit_code);
void AddTokensCommand(CLI::App& app, int* exit_code);
void AddCalibrateCommand(CLI::App& app, int* exit_code);
void AddRolloutCommand(CLI::App& app, int* exit_code);
void AddFirmwareCommand(CLI::App& app, int* exit_code);

}  // namespace uwb
