// OmloxHubClient: a small blocking HTTP/1.1 client for pushing JSON to an external omlox hub
// (issue 16; docs/omlox.md "Pushing to an omlox hub"): http:// or https:// (TLS 1.2+, the peer's
// certificate checked against a CA file or the system's CA directory, and its host name), one
// keep-alive connection reopened when the hub closes it, a bearer token when configured, and a
// timeout on every connect, write and read.
// Blocking: call it from a thread of its own (OmloxHubPush), never from the io thread or ingest.
// Thread-safety: none; one thread uses one client.
#pragma once

#include <chrono>
#include <cstdint>
#include <memory>
#include <string>
#include <string_view>

#include "core/common/status.h"

namespace uwb {

struct OmloxHubUrl {
  bool tls = false;
  std::string host;       // a name or a literal address (IPv6 in brackets in the URL)
  uint16_t port = 0;      // 80 / 443 unless given
  std::string base_path;  // "" or "/prefix" without a trailing '/'; requests go to base_path + path
};

// Parses http://host[:port][/base] or https://...; kInvalidArgument naming what is wrong.
Result<OmloxHubUrl> ParseOmloxHubUrl(std::string_view url);

struct OmloxHubClientOptions {
  OmloxHubUrl url;
  std::string token;      // "" = no Authorization header
  std::string ca_file;    // https: PEM CA bundle; "" = the system's default CA paths
  std::chrono::milliseconds timeout{2000};  // per connect / request
};

class OmloxHubClient {
 public:
  explicit OmloxHubClient(OmloxHubClientOptions options);
  ~OmloxHubClient();
  OmloxHubClient(const OmloxHubClient&) = delete;
  OmloxHubClient& operator=(const OmloxHubClient&) = delete;

  // PUT base_path + `path` with a JSON body. OK on a 2xx answer. Otherwise kUnavailable (resolve,
  // connect, TLS, timeout, connection lost; the connection is dropped and reopened on the next call)
  // or kFailedPrecondition naming the HTTP status and the start of the hub's answer.
  Status Put(const std::string& path, const std::string& json_body);

 private:
  struct Connection;
  OmloxHubClientOptions options_;
  std::unique_ptr<Connection> conn_;
};

}  // namespace uwb
