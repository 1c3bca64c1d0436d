// BareIngestLoop: the floor under the gateway's ingest, for bench/gateway_bench. One receiver thread
// does what every receiver of the device protocol must do and nothing else: recvmmsg batches on the
// gateway's sockets (daemon/ingest/udp_socket.h UdpEndpoints, kBatch datagrams per call), the frame
// header, the sending device's FrameOpener (core/protocol: replay window, ChaCha20-Poly1305) and the
// protobuf parse of the Uplink. No rate limiting, device records, estimator, hub or store.
//
// Bench-only (host, threads). Thread-safety: Open/AddDevice/Start/Stop from one thread; the
// counters may be read from any thread while it runs.
#pragma once

#include <atomic>
#include <cstdint>
#include <string>
#include <thread>
#include <unordered_map>

#include "core/protocol/frame_codec.h"
#include "daemon/ingest/udp_socket.h"

namespace uwb {

class BareIngestLoop {
 public:
  BareIngestLoop() = default;
  ~BareIngestLoop() { Stop(); }
  BareIngestLoop(const BareIngestLoop&) = delete;
  BareIngestLoop& operator=(const BareIngestLoop&) = delete;

  // Opens the sockets on `bind` (UdpEndpoints rules), port 0 (a free one).
  Status Open(const std::string& bind);
  uint16_t port() const { return udp_.port(); }
  // Sealed uplinks of `device_id` are opened with `rx_key` (the board's session tx key). Before Start().
  void AddDevice(uint64_t device_id, const SessionKey& rx_key);

  void Start();
  void Stop();  // joins the receiver thread and closes the sockets

  uint64_t parsed() const { return parsed_.load(std::memory_order_relaxed); }      // Uplinks parsed
  uint64_t rejected() const { return rejected_.load(std::memory_order_relaxed); }  // any other datagram

 private:
  void Loop();

  UdpEndpoints udp_;
  std::unordered_map<uint64_t, FrameOpener> openers_;
  std::thread thread_;
  std::atomic<bool> stop_{false};
  std::atomic<uint64_t> parsed_{0};
  std::atomic<uint64_t> rejected_{0};
};

}  // namespace uwb
