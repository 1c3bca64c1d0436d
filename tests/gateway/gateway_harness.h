// GatewayHarness: a GatewayCore (daemon/core/gateway_core.h) on a real SQLite file, with a fake
// clock, an in-memory datagram network and a store executor the test runs by hand — no threads, no
// sockets, no sleeps. Boards are TestBoards in in-memory mode, each at its own fake address.
//
//   FakeClock            mono and wall time move only when the test says (Advance, JumpWall).
//   MemoryNetwork        what the gateway sends (DatagramTransport) and what boards send, queued
//                        both ways; a per-direction `lose` filter drops datagrams on purpose.
//   ManualStoreExecutor  jobs wait until Pump/RunStore; set_stalled(true) holds them (a stalled
//                        disk), FailNext(n, status) fails the next n instead of running them.
// Pump() moves everything that can move (store jobs, uplinks, downlinks) until nothing does, at
// the current time; Tick() runs the core's housekeeping. Not thread-safe.
#pragma once

#include <arpa/inet.h>
#include <gtest/gtest.h>

#include <cstring>
#include <deque>
#include <functional>
#include <map>
#include <optional>
#include <memory>
#include <string>
#include <vector>

#include "core/protocol/protocol_init.h"
#include "daemon/core/gateway_core.h"
#include "daemon/hub/position_hub.h"
#include "daemon/metrics/metrics_registry.h"
#include "tests/gateway/test_board.h"
#include "tests/support/process_util.h"

namespace uwb::testing {

class FakeClock final : public uwb::Clock {
 public:
  uwb::Now now() const override { return now_; }
  void Advance(int64_t ns) {
    now_.mono_ns += ns;
    now_.wall_ns += ns;
  }
  void JumpWall(int64_t ns) { now_.wall_ns += ns; }  // NTP step, operator: mono does not move

 private:
  uwb::Now now_{5'000'000'000, 1'780'000'000'000'000'000};
};

inline PeerAddress FakeAddress(uint32_t host, uint16_t port = 7000) {
  PeerAddress a;
  sockaddr_in in{};
  in.sin_family = AF_INET;
  in.sin_port = htons(port);
  in.sin_addr.s_addr = htonl(0x0A000000u | host);  // 10.0.0.host
  std::memcpy(&a.addr, &in, sizeof in);
  a.len = sizeof in;
  return a;
}

struct Datagram {
  std::vector<uint8_t> bytes;
  PeerAddress peer;  // downlink: destination; uplink: source
};

class MemoryNetwork final : public DatagramTransport {
 public:
  bool Send(std::span<const uint8_t> bytes, const PeerAddress& to) override {
    Datagram d{std::vector<uint8_t>(bytes.begin(), bytes.end()), to};
    ++sent_down;
    if (lose_down && lose_down(d)) return true;  // queued, then lost on the way
    down.push_back(std::move(d));
    return true;
  }
  void SendUp(const std::vector<uint8_t>& bytes, const PeerAddress& from) {
    Datagram d{bytes, from};
    if (lose_up && lose_up(d)) return;
    up.push_back(std::move(d));
  }
  std::deque<Datagram> down, up;
  std::function<bool(const Datagram&)> lose_down, lose_up;
  uint64_t sent_down = 0;
};

class ManualStoreExecutor final : public StoreExecutor {
 public:
  explicit ManualStoreExecutor(Store* store) : store_(store) {}
  void Submit(std::unique_ptr<StoreJob> job) override { queue_.push_back(std::move(job)); }
  // Runs (or fails) queued jobs in order and completes them, until none is left; returns how many.
  size_t RunAll() {
    size_t n = 0;
    while (!stalled_ && !queue_.empty()) {
      std::unique_ptr<StoreJob> job = std::move(queue_.front());
      queue_.pop_front();
      if (fail_next_ > 0) {
        --fail_next_;
        job->Fail(fail_with_);
      } else {
        job->Run(*store_);
      }
      if (job->has_completion()) job->Complete();
      ++n;
    }
    ran_ += n;
    return n;
  }
  void set_stalled(bool stalled) { stalled_ = stalled; }
  void FailNext(size_t n, Status why) {
    fail_next_ = n;
    fail_with_ = std::move(why);
  }
  size_t queued() const { return queue_.size(); }
  size_t ran() const { return ran_; }

 private:
  Store* store_;
  std::deque<std::unique_ptr<StoreJob>> queue_;
  bool stalled_ = false;
  size_t fail_next_ = 0;
  Status fail_with_;
  size_t ran_ = 0;
};

// One gateway on the SQLite file <dir>/uwbd.db; destroy it and make another on the same dir to
// restart. Boards attach with Attach (they keep their sessions across a gateway restart).
class GatewayHarness {
 public:
  GatewayHarness(const std::string& dir, const KeyPair& key, GatewayCoreOptions options,
                 FakeClock* shared_clock = nullptr)
      : clock_(shared_clock != nullptr ? shared_clock : &own_clock_) {
    auto opened = Store::Open(dir + "/uwbd.db");
    EXPECT_TRUE(opened.ok()) << opened.status().ToString();
    store = std::move(opened).value();
    executor = std::make_unique<ManualStoreExecutor>(store.get());
    core = std::make_unique<GatewayCore>(options, key, *clock_, net, *executor, metrics, hub);
    const Status st = core->Load(*store, clock_->now());
    EXPECT_TRUE(st.ok()) << st.ToString();
  }
  ~GatewayHarness() {
    core->Flush(clock_->now());
    executor->set_stalled(false);
    executor->RunAll();
    core.reset();
    if (auto st = store->FlushPositions(); !st.ok()) ADD_FAILURE() << st.ToString();
  }

  FakeClock& clock() { return *clock_; }

  // A board at fake address 10.0.0.host; its datagrams go through the network's uplink queue.
  void Attach(TestBoard& board, uint32_t host) {
    const PeerAddress a = FakeAddress(host);
    boards_.push_back({&board, a});
    board.set_outbox([this, a](const std::vector<uint8_t>& d) { net.SendUp(d, a); });
  }
  // Re-attaches every board of `other` (boards outlive a gateway restart).
  void AttachAll(const GatewayHarness& other) {
    for (const auto& b : other.boards_) {
      boards_.push_back(b);
      b.board->set_outbox([this, a = b.address](const std::vector<uint8_t>& d) { net.SendUp(d, a); });
    }
  }
  // A datagram from any address (an attacker's, a replay).
  void Inject(const std::vector<uint8_t>& bytes, const PeerAddress& from) { net.SendUp(bytes, from); }

  // Moves store jobs, uplinks and downlinks at the current time until nothing moves. Downlinks that
  // open at a board are appended to `received` (per board, by device id); others go to `stray`.
  void Pump() {
    for (int round = 0; round < 1000; ++round) {
      bool moved = executor->RunAll() > 0;
      while (!net.up.empty()) {
        Datagram d = std::move(net.up.front());
        net.up.pop_front();
        ReceivedDatagram r;
        r.bytes = std::span<const uint8_t>(d.bytes.data(), d.bytes.size());
        r.from = d.peer;
        r.rx_realtime_ns = clock_->now().wall_ns;
        core->OnDatagram(r, clock_->now());
        moved = true;
      }
      while (!net.down.empty()) {
        Datagram d = std::move(net.down.front());
        net.down.pop_front();
        moved = true;
        bool delivered = false;
        for (auto& b : boards_) {
          if (!(b.address == d.peer)) continue;
          delivered = true;
          v1::Downlink out;
          if (b.board->Accept(d.bytes, &out)) received[b.board->device_id()].push_back(out);
        }
        if (!delivered) stray.push_back(std::move(d));
      }
      if (!moved) return;
    }
    ADD_FAILURE() << "the harness did not settle in 1000 rounds";
  }
  // Housekeeping at the current time, then Pump.
  void Tick() {
    core->OnTick(clock_->now());
    Pump();
  }
  // Moves time in steps of `step_ns`, ticking and pumping at every step.
  void Run(int64_t duration_ns, int64_t step_ns = 50'000'000) {
    for (int64_t t = 0; t < duration_ns; t += step_ns) {
      clock_->Advance(step_ns);
      Tick();
    }
  }

  // Items of `item_case` a board received so far; the downlinks that carried them are forgotten.
  std::vector<v1::DownlinkMessage> Take(uint64_t device_id, v1::DownlinkMessage::ItemCase item_case) {
    std::vector<v1::DownlinkMessage> out;
    std::vector<v1::Downlink> keep;
    for (v1::Downlink& d : received[device_id]) {
      bool taken = false;
      for (const auto& m : d.items()) {
        if (m.item_case() == item_case) {
          out.push_back(m);
          taken = true;
        }
      }
      if (!taken) keep.push_back(std::move(d));
    }
    received[device_id] = std::move(keep);
    return out;
  }

  // An operator change; the result once it completed (Pump runs the store), or nullopt.
  template <typename F>
  std::optional<Result<ControlReply>> Control(F call) {
    auto result = std::make_shared<std::optional<Result<ControlReply>>>();
    call(*core, [result](Result<ControlReply> r) { *result = std::move(r); });
    Pump();
    return *result;
  }

  // The value of one sample of /metrics, e.g. "uwbd_config_pushes_sent_total" or
  // "uwbd_datagrams_dropped_total{reason=\"replayed\"}"; -1 if absent.
  double metric(const std::string& sample) const {
    const std::string text = "\n" + metrics.RenderPrometheus();
    const size_t at = text.find("\n" + sample + " ");
    if (at == std::string::npos) return -1;
    return std::stod(text.substr(at + sample.size() + 2));
  }

  FakeClock own_clock_;
  FakeClock* clock_;
  MetricsRegistry metrics;
  PositionHub hub{&metrics};
  MemoryNetwork net;
  std::unique_ptr<Store> store;
  std::unique_ptr<ManualStoreExecutor> executor;
  std::unique_ptr<GatewayCore> core;
  std::map<uint64_t, std::vector<v1::Downlink>> received;
  std::vector<Datagram> stray;

 private:
  struct Attached {
    TestBoard* board;
    PeerAddress address;
  };
  std::vector<Attached> boards_;
};

}  // namespace uwb::testing
