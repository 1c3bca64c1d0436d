#include "bench/bare_ingest_loop.h"

#include <poll.h>

#include <array>
#include <vector>

#include "core/protocol/frame_header.h"
#include "uwb/v1/device.pb.h"

namespace uwb {

Status BareIngestLoop::Open(const std::string& bind) { return udp_.Open(bind, 0); }

void BareIngestLoop::AddDevice(uint64_t device_id, const SessionKey& rx_key) {
  auto [it, inserted] = openers_.try_emplace(device_id, Direction::kUplink);
  (void)inserted;
  it->second.SetSession(device_id, rx_key);
}

void BareIngestLoop::Start() {
  stop_ = false;
  thread_ = std::thread([this] { Loop(); });
}

void BareIngestLoop::Stop() {
  stop_ = true;
  if (thread_.joinable()) thread_.join();
  udp_.Close();
}

void BareIngestLoop::Loop() {
  std::array<ReceivedDatagram, UdpEndpoints::kBatch> batch{};
  std::array<uint8_t, kMaxDatagramBytes> payload{};
  v1::Uplink uplink;
  std::vector<pollfd> fds;
  for (int fd : udp_.fds()) fds.push_back(pollfd{fd, POLLIN, 0});
  while (!stop_.load(std::memory_order_relaxed)) {
    if (::poll(fds.data(), fds.size(), 20) <= 0) continue;
    for (size_t s = 0; s < fds.size(); ++s) {
      if ((fds[s].revents & POLLIN) == 0) continue;
      for (size_t n; (n = udp_.Receive(s, batch)) > 0;) {
        uint64_t ok = 0;
        for (size_t i = 0; i < n; ++i) {
          FrameHeader header;
          if (ParseFrameHeader(batch[i].bytes, &header) != HeaderError::kNone) continue;
          const auto it = openers_.find(header.device_id);
          if (it == openers_.end()) continue;
          const OpenedFrame f = it->second.Open(batch[i].bytes, payload);
          if (f.kind != OpenedFrame::Kind::kSealed) continue;
          if (uplink.ParseFromArray(payload.data(), static_cast<int>(f.payload_size))) ++ok;
        }
        parsed_.fetch_add(ok, std::memory_order_relaxed);
        rejected_.fetch_add(n - ok, std::memory_order_relaxed);
        if (n < UdpEndpoints::kBatch) break;
      }
    }
  }
}

}  // namespace uwb
