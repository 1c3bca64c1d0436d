// WebSocket endpoint of a server-streaming RPC (used by RestGateway; not a public API).
//
// StartWsStream takes over an upgrade request: it binds the request message from the query, opens
// the gRPC stream over `channel` (Authorization header or ?access_token= as metadata) and waits for
// the server's initial metadata "uwb-stream: open" (sent once the call is authorized). Without it the
// client gets a plain HTTP error response (401/403/400 ... as RestError) and no upgrade. Otherwise
// the WebSocket handshake completes and each streamed message is sent as one JSON text frame; the
// end of the stream closes the socket with the final status as reason. A client that closes (close
// frame), resets or disconnects cancels the gRPC call at once, whether or not messages are flowing,
// and its socket is closed then; the session (queue, thread) ends with the call. Pings find a peer
// that vanished silently (60 s without a frame). At most 256 frames wait for a slow client; older ones are
// dropped (the PositionUpdate's dropped_before counts only the hub's drops).
// Threads: one per stream for the gRPC side; socket I/O stays on the stream's executor.
#pragma once

#include <grpcpp/channel.h>

#include <atomic>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "daemon/api/rest_binding.h"
#include "daemon/http/http_router.h"

namespace uwb {

// `route` null: no rule matched (404). `open_streams` counts live sessions; `closing` ends them.
// `stream` is plain TCP (ws) or TLS (wss); the session works the same on both.
void StartWsStream(HttpUpgradeStream stream, HttpRequest request, const RestRoute* route,
                   std::vector<std::pair<std::string, std::string>> bindings, std::shared_ptr<grpc::Channel> channel,
                   std::shared_ptr<std::atomic<size_t>> open_streams, std::shared_ptr<std::atomic<bool>> closing);

// Initial metadata a streaming service sends once the call is accepted.
inline constexpr const char* kStreamOpenKey = "uwb-stream";

}  // namespace uwb
