// Fake clock, UDP and storage for firmware state-machine tests (test-only, host).
#pragma once

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <deque>
#include <optional>
#include <vector>

#include "firmware/hal/clock.h"
#include "firmware/hal/flash.h"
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

// A power budget shared by storage and flash: after `bytes_left` more bytes written (a flash erase
// counts as one), power is gone and every write fails until Repower(). Unset: unlimited.
struct PowerRail {
  std::optional<size_t> bytes_left;
  size_t spent = 0;  // bytes (and erases) written since construction
  bool cut = false;  // a write failed for lack of power since the last Repower()
  bool Spend() {
    if (bytes_left && *bytes_left == 0) {
      cut = true;
      return false;
    }
    if (bytes_left) --*bytes_left;
    ++spent;
    return true;
  }
  void Repower() {
    bytes_left.reset();
    cut = false;
  }
};

// In-memory storage (fresh = 0xFF) whose power fails after `tear_after_bytes` more bytes written
// in total, across Write() calls (then every Write fails with kUnavailable until Repower()); or,
// with `rail` set, when the shared PowerRail runs out.
class TearingStorage final : public hal::Storage {
 public:
  explicit TearingStorage(size_t size = 16 * 1024, PowerRail* power = nullptr) : bytes(size, 0xFF), rail(power) {}
  size_t Size() const override { return bytes.size(); }
  Status Read(size_t offset, uint8_t* out, size_t len) const override {
    if (offset > bytes.size() || len > bytes.size() - offset) return Status(StatusCode::kOutOfRange, "range");
    std::memcpy(out, bytes.data() + offset, len);
    return Status::Ok();
  }
  Status Write(size_t offset, const uint8_t* data, size_t len) override {
    if (offset > bytes.size() || len > bytes.size() - offset) return Status(StatusCode::kOutOfRange, "range");
    for (size_t i = 0; i < len; ++i) {
      if (rail != nullptr && !rail->Spend()) return Status(StatusCode::kUnavailable, "power lost");
      if (tear_after_bytes && *tear_after_bytes == 0) return Status(StatusCode::kUnavailable, "power lost");
      if (tear_after_bytes) --*tear_after_bytes;
      bytes[offset + i] = data[i];
    }
    return Status::Ok();
  }
  void Repower() { tear_after_bytes.reset(); }
  std::vector<uint8_t> bytes;
  std::optional<size_t> tear_after_bytes;
  PowerRail* rail = nullptr;
};

// In-memory A/B flash with NOR semantics (as sim::SimFlash) on a PowerRail: a write stops at the
// byte where power runs out; an erase without power erases the first half of the slot and fails.
// Reboot() models the reset (the running slot becomes the boot slot).
class TearingFlash final : public hal::Flash {
 public:
  TearingFlash(size_t slot_size, PowerRail* power) : slots(2, std::vector<uint8_t>(slot_size, 0xFF)), rail(power) {}
  int SlotCount() const override { return int(slots.size()); }
  size_t SlotSize() const override { return slots[0].size(); }
  int RunningSlot() const override { return running; }
  int BootSlot() const override { return boot; }
  Status Erase(int slot) override {
    if (Status s = Check(slot, 0, 0, true); !s.ok()) return s;
    auto& b = slots[size_t(slot)];
    if (!rail->Spend()) {
      std::fill(b.begin(), b.begin() + std::ptrdiff_t(b.size() / 2), uint8_t{0xFF});
      return Status(StatusCode::kUnavailable, "power lost");
    }
    std::fill(b.begin(), b.end(), uint8_t{0xFF});
    return Status::Ok();
  }
  Status Write(int slot, size_t offset, const uint8_t* data, size_t len) override {
    if (Status s = Check(slot, offset, len, true); !s.ok()) return s;
    for (size_t i = 0; i < len; ++i) {
      if (!rail->Spend()) return Status(StatusCode::kUnavailable, "power lost");
      slots[size_t(slot)][offset + i] &= data[i];
    }
    return Status::Ok();
  }
  Status Read(int slot, size_t offset, uint8_t* out, size_t len) const override {
    if (Status s = Check(slot, offset, len, false); !s.ok()) return s;
    if (len != 0) std::memcpy(out, slots[size_t(slot)].data() + offset, len);
    return Status::Ok();
  }
  Status MarkBoot(int slot) override {
    if (Status s = Check(slot, 0, 0, false); !s.ok()) return s;
    boot = slot;
    return Status::Ok();
  }
  void Reboot() { running = boot; }

  std::vector<std::vector<uint8_t>> slots;
  PowerRail* rail;
  int running = 0;
  int boot = 0;

 private:
  Status Check(int slot, size_t offset, size_t len, bool writing) const {
    if (slot < 0 || slot >= SlotCount()) return Status(StatusCode::kInvalidArgument, "no such slot");
    if (offset > SlotSize() || len > SlotSize() - offset) return Status(StatusCode::kOutOfRange, "outside the slot");
    if (writing && slot == running) return Status(StatusCode::kFailedPrecondition, "slot is running");
    return Status::Ok();
  }
};

}  // namespace uwb::testing
