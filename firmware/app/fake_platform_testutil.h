// Fake clock, UDP and storage for firmware state-machine tests (test-only, host).
#pragma once

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <deque>
#include <optional>
#include <vector>

#include "firmware/hal/clock.h"
#include "firmware/hal/storage.h"
#include "firmware/hal/udp.h"

namespace uwb::testing {

// Time moves only when the test says so; Advance() fires the timer when its deadline passes.
class FakeClock final : public hal::Clock {
 public:
  int64_t NowNs() const override { return now_ns; }
  void SetTimerSink(hal::TimerSink* sink) override { sink_ = sink; }
  void SetTimer(int64_t deadline_ns) override { deadline_ = deadline_ns; }
  void CancelTimer() override { deadline_.reset(); }
  // Moves time forward to `t_ns`, firing every expiry on the way.
  void AdvanceTo(int64_t t_ns) {
    while (deadline_ && *deadline_ <= t_ns) {
      now_ns = std::max(now_ns, *deadline_);
      deadline_.reset();
      if (sink_ != nullptr) sink_->OnTimer();
    }
    now_ns = std::max(now_ns, t_ns);
  }
  std::optional<int64_t> deadline() const { return deadline_; }
  int64_t now_ns = 0;

 private:
  hal::TimerSink* sink_ = nullptr;
  std::optional<int64_t> deadline_;
};

class FakeUdp final : public hal::Udp {
 public:
  Status SetGateway(const hal::UdpEndpoint& g) override {
    if (g.port == 0) return Status(StatusCode::kInvalidArgument, "port 0");
    has_gateway = true;
    return Status::Ok();
  }
  Status Send(const uint8_t* data, size_t len) override {
    if (!has_gateway) return Status(StatusCode::kFailedPrecondition, "no gateway");
    if (len > hal::kMaxDatagramBytes) return Status(StatusCode::kInvalidArgument, "too long");
    sent.emplace_back(data, data + len);
    return Status::Ok();
  }
  Result<size_t> Receive(uint8_t* out, size_t capacity) override {
    if (inbound.empty()) return size_t{0};
    std::vector<uint8_t> d = std::move(inbound.front());
    inbound.pop_front();
    if (d.size() > capacity) return Status(StatusCode::kResourceExhausted, "too long");
    std::memcpy(out, d.data(), d.size());
    return d.size();
  }
  bool has_gateway = false;
  std::vector<std::vector<uint8_t>> sent;
  std::deque<std::vector<uint8_t>> inbound;
};

// In-memory storage (fresh = 0xFF) whose power fails after `tear_after_bytes` more bytes written
// in total, across Write() calls (then every Write fails with kUnavailable until Repower()).
class TearingStorage final : public hal::Storage {
 public:
  explicit TearingStorage(size_t size = 4096) : bytes(size, 0xFF) {}
  size_t Size() const override { return bytes.size(); }
  Status Read(size_t offset, uint8_t* out, size_t len) const override {
    if (offset > bytes.size() || len > bytes.size() - offset) return Status(StatusCode::kOutOfRange, "range");
    std::memcpy(out, bytes.data() + offset, len);
    return Status::Ok();
  }
  Status Write(size_t offset, const uint8_t* data, size_t len) override {
    if (offset > bytes.size() || len > bytes.size() - offset) return Status(StatusCode::kOutOfRange, "range");
    for (size_t i = 0; i < len; ++i) {
      if (tear_after_bytes && *tear_after_bytes == 0) return Status(StatusCode::kUnavailable, "power lost");
      if (tear_after_bytes) --*tear_after_bytes;
      bytes[offset + i] = data[i];
    }
    return Status::Ok();
  }
  void Repower() { tear_after_bytes.reset(); }
  std::vector<uint8_t> bytes;
  std::optional<size_t> tear_after_bytes;
};

}  // namespace uwb::testing
