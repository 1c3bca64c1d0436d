#include "sdk/uwbctl/api_cli.h"

#include <google/protobuf/util/json_util.h>

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iostream>

namespace uwb {

void AddApiFlags(CLI::App* cmd, ApiCliOptions* o) {
  if (const char* s = std::getenv("UWB_SERVER")) o->server = s;
  cmd->add_option("--server", o->server, "uwbd gRPC address HOST:PORT (env UWB_SERVER)");
  cmd->add_option("--token", o->token, "API token (else env UWB_TOKEN, else <state-dir>/admin.token)");
  cmd->add_option("--state-dir", o->state_dir, "uwbd state directory, for admin.token");
  cmd->add_flag("--tls", o->tls, "connect with TLS");
  cmd->add_option("--tls-ca", o->tls_ca, "PEM file of the CA that signed uwbd's certificate");
  cmd->add_flag("--json", o->json, "print JSON (for scripts) instead of tables");
  cmd->add_option("--timeout-ms", o->timeout_ms, "deadline of each call, ms");
}

std::unique_ptr<client::Client> ConnectClient(const ApiCliOptions& o, int* exit_code) {
  client::ConnectOptions c;
  c.target = o.server;
  c.token = o.token;
  if (c.token.empty()) {
    if (const char* t = std::getenv("UWB_TOKEN")) c.token = t;
  }
  if (c.token.empty()) {
    std::ifstream in(o.state_dir + "/admin.token");
    std::getline(in, c.token);
  }
  if (c.token.empty()) {
    std::cerr << "uwbctl: no API token: pass --token, set UWB_TOKEN or use --state-dir of uwbd\n";
    *exit_code = kExitDenied;
    return nullptr;
  }
  c.tls = o.tls || !o.tls_ca.empty();
  c.tls_ca_file = o.tls_ca;
  c.timeout = std::chrono::milliseconds(o.timeout_ms);
  std::string error;
  auto client = client::Client::Connect(c, &error);
  if (!client) {
    std::cerr << "uwbctl: " << error << "\n";
    *exit_code = kExitBadInput;
  }
  return client;
}

int ExitCodeOf(const grpc::Status& st) {
  switch (st.error_code()) {
    case grpc::StatusCode::OK: return kExitOk;
    case grpc::StatusCode::INVALID_ARGUMENT:
    case grpc::StatusCode::OUT_OF_RANGE: return kExitBadInput;
    case grpc::StatusCode::UNAVAILABLE:
    case grpc::StatusCode::DEADLINE_EXCEEDED: return kExitUnreachable;
    case grpc::StatusCode::UNAUTHENTICATED:
    case grpc::StatusCode::PERMISSION_DENIED: return kExitDenied;
    case grpc::StatusCode::NOT_FOUND: return kExitNotFound;
    case grpc::StatusCode::ALREADY_EXISTS:
    case grpc::StatusCode::FAILED_PRECONDITION:
    case grpc::StatusCode::ABORTED: return kExitConflict;
    default: return kExitServer;
  }
}

int ReportStatus(const std::string& what, const grpc::Status& st) {
  if (st.ok()) return kExitOk;
  static const char* const kNames[] = {"OK", "CANCELLED", "UNKNOWN", "INVALID_ARGUMENT", "DEADLINE_EXCEEDED",
                                       "NOT_FOUND", "ALREADY_EXISTS", "PERMISSION_DENIED", "RESOURCE_EXHAUSTED",
                                       "FAILED_PRECONDITION", "ABORTED", "OUT_OF_RANGE", "UNIMPLEMENTED",
                                       "INTERNAL", "UNAVAILABLE", "DATA_LOSS", "UNAUTHENTICATED"};
  const int c = static_cast<int>(st.error_code());
  std::cerr << "uwbctl: " << what << ": " << (c >= 0 && c <= 16 ? kNames[c] : "UNKNOWN") << ": "
            << st.error_message() << "\n";
  return ExitCodeOf(st);
}

void PrintJson(const google::protobuf::Message& m) { std::cout << ApiMessageToJson(m) << "\n"; }

CLI::Validator BoardIdArg() {
  return CLI::Validator(
      [](std::string& text) {
        uint64_t id = 0;
        if (!ParseBoardId(text, &id)) return "'" + text + "' is not " + kBoardIdForms;
        text = std::to_string(id);  // what the uint64 option then reads
        return std::string();
      },
      "BOARD_ID");
}

void PrintTable(const std::vector<std::string>& header, const std::vector<std::vector<std::string>>& rows) {
  std::vector<size_t> w(header.size());
  for (size_t i = 0; i < header.size(); ++i) w[i] = header[i].size();
  for (const auto& r : rows) {
    for (size_t i = 0; i < r.size() && i < w.size(); ++i) w[i] = std::max(w[i], r[i].size());
  }
  auto line = [&](const std::vector<std::string>& r) {
    std::string s;
    for (size_t i = 0; i < w.size(); ++i) {
      const std::string& c = i < r.size() ? r[i] : std::string();
      s += c;
      if (i + 1 < w.size()) s += std::string(w[i] - c.size() + 2, ' ');
    }
    while (!s.empty() && s.back() == ' ') s.pop_back();
    std::cout << s << "\n";
  };
  line(header);
  for (const auto& r : rows) line(r);
}

std::string FormatNumber(double v, int decimals) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", decimals, v);
  return buf;
}

}  // namespace uwb
