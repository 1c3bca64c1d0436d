// Test helpers for daemon/ota: a clock moved by hand, boards that record the commands they get, a
// fleet and an image catalogue, and an engine over a real Store in a temporary directory.
#pragma once

#include <gtest/gtest.h>

#include <map>
#include <memory>
#include <set>
#include <string>
#include <vector>

#include "daemon/ota/rollout_engine.h"
#include "daemon/store/store.h"
#include "daemon/store/store_test_util.h"

namespace uwb::ota_test {

class ManualClock final : public Clock {
 public:
  Now now() const override { return n_; }
  void Advance(int64_t ms) {
    n_.mono_ns += ms * 1'000'000;
    n_.wall_ns += ms * 1'000'000;
  }

 private:
  Now n_{1'000'000'000, 1'700'000'000'000'000'000};
};

struct Command {
  enum Kind { kOffer, kApply, kAbort } kind;
  uint64_t device_id;
  uint32_t arg;  // image id / delay
};

class FakeBoards final : public BoardOtaControl {
 public:
  void Offer(uint64_t d, uint32_t image) override { log.push_back({Command::kOffer, d, image}); }
  void Apply(uint64_t d, uint32_t delay) override { log.push_back({Command::kApply, d, delay}); }
  void Abort(uint64_t d) override { log.push_back({Command::kAbort, d, 0}); }
  size_t Count(Command::Kind k, uint64_t d) const {
    size_t n = 0;
    for (const Command& c : log) n += c.kind == k && c.device_id == d;
    return n;
  }
  std::vector<Command> log;
};

inline v1::OtaStatus OtaStat(v1::OtaState s, uint32_t image, const std::string& running, v1::OtaError e = v1::OTA_ERROR_NONE,
                            const std::string& detail = "") {
  v1::OtaStatus st;
  st.set_state(s);
  st.set_image_id(image);
  st.set_running_version(running);
  st.set_error(e);
  st.set_error_detail(detail);
  return st;
}

// An engine over a real store file; Reopen() drops the engine and store without any shutdown
// call of the engine (as kill -9 would) and opens both again on the same file.
class Harness {
 public:
  Harness() { Reopen(); }
  void Reopen() {
    engine.reset();
    store.reset();
    auto s = Store::Open(dir.File("uwbd.db"));
    ASSERT_TRUE(s.ok()) << s.status().ToString();
    store = std::move(*s);
    RolloutEngineDeps d;
    d.store = store.get();
    d.control = &boards;
    d.clock = &clock;
    d.fleet = [this]() -> Result<std::vector<FleetBoard>> {
      std::vector<FleetBoard> out = fleet;
      for (FleetBoard& f : out) f.last_seen_ms = silent.count(f.device_id) ? 1 : clock.now().wall_ms();
      return out;
    };
    d.image = [this](uint32_t id) -> std::optional<ImageInfo> {
      auto it = images.find(id);
      if (it == images.end()) return std::nullopt;
      return it->second;
    };
    d.on_event = [this](const RolloutEventRecord& e) { events.push_back(e); };
    auto e = RolloutEngine::Open(d);
    ASSERT_TRUE(e.ok()) << e.status().ToString();
    engine = std::move(*e);
  }
  void AddBoards(int n, const std::string& role, int64_t site = 0, const std::string& version = "1.0.0",
                 uint64_t first = 0) {
    if (first == 0) first = 0x100 + fleet.size();
    for (int i = 0; i < n; ++i) fleet.push_back({first + static_cast<uint64_t>(i), role, "B1", version, site});
  }
  // The board walks through download -> ready; with `confirm` also trial -> applied once applied.
  void Download(uint64_t d, uint32_t image = 7) {
    engine->OnOtaStatus(d, OtaStat(v1::OTA_STATE_DOWNLOADING, image, "1.0.0"));
    engine->OnOtaStatus(d, OtaStat(v1::OTA_STATE_READY, image, "1.0.0"));
  }
  void Confirm(uint64_t d, uint32_t image = 7) {
    engine->OnBoardOnline(d, "2.0.0");
    engine->OnOtaStatus(d, OtaStat(v1::OTA_STATE_APPLIED, image, "2.0.0"));
  }
  // A copy of the rollout (fails the test when there is none).
  StoredRollout Snap(uint32_t rollout) const {
    auto r = engine->Get(rollout);
    EXPECT_TRUE(r.ok()) << r.status().ToString();
    return r.ok() ? *r : StoredRollout{};
  }
  BoardOtaState StateOf(uint32_t rollout, uint64_t d) const {
    for (const auto& b : Snap(rollout).boards) {
      if (b.device_id == d) return b.state;
    }
    ADD_FAILURE() << "no board " << d;
    return BoardOtaState::kQueued;
  }
  RolloutRequest Request(const std::string& role = "tag", const std::string& waves = "1,10%,100%") const {
    RolloutRequest q;
    q.image_id = 7;
    q.target.kind = RolloutTargetKind::kRole;
    q.target.value = role;
    q.waves = waves;
    q.who = "test";
    return q;
  }

  testing_util::TempDir dir;
  ManualClock clock;
  FakeBoards boards;
  std::vector<FleetBoard> fleet;   // every board heard just now, but those in `silent` (heard at 1 ms)
  std::set<uint64_t> silent;
  std::map<uint32_t, ImageInfo> images{{7, ImageInfo{7, "2.0.0", "B1"}}};
  std::vector<RolloutEventRecord> events;
  std::unique_ptr<Store> store;
  std::unique_ptr<RolloutEngine> engine;
};

}  // namespace uwb::ota_test
