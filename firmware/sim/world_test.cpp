#include "firmware/sim/world.h"

#include <gtest/gtest.h>

#include <string>
#include <vector>

namespace uwb::sim {
namespace {

struct Count : hal::RadioEventSink {
  int received = 0;
  void OnRadioEvent(hal::RadioEvent e) override { received += e == hal::RadioEvent::kPacketReceived; }
};

Scenario PaperRoom() {
  ScenarioOrError r = LoadScenario(std::string(UWB_SIM_SCENARIO_DIR) + "/paper-room.toml");
  EXPECT_TRUE(r.ok());
  return r.scenario();
}

TEST(World, BuildsBoardsFromScenarioAndCarriesFrames) {
  World w(PaperRoom());
  ASSERT_EQ(w.board_count(), 6u);
  Board* tag = w.FindBoard(1);
  ASSERT_NE(tag, nullptr);
  EXPECT_EQ(tag->role, BoardRole::kTag);
  EXPECT_EQ(w.board(0).role, BoardRole::kAnchor);
  EXPECT_EQ(w.board(0).configured_position, Eigen::Vector3d(0.81, 3.63, 3.01));
  // Truth follows the motion; anchors stand still.
  EXPECT_TRUE(w.TruthAt(1, 2 * kPsPerS)->isApprox(Eigen::Vector3d(4, 2, 1)));
  EXPECT_EQ(*w.TruthAt(6, 5 * kPsPerS), Eigen::Vector3d(2.77, 0.07, 0.91));
  // Boards differ: crystals and true antenna delays are drawn per board within the spreads.
  EXPECT_NE(w.board(0).radio.params().clock.initial_ppm, w.board(1).radio.params().clock.initial_ppm);
  for (size_t i = 0; i < w.board_count(); ++i) {
    EXPECT_LE(std::abs(w.board(i).radio.params().clock.initial_ppm), 10.0);
    EXPECT_LE(std::abs(w.board(i).radio.params().true_tx_antenna_delay_ticks - 16385), 16.0);
    EXPECT_EQ(w.board(i).radio.configured_tx_antenna_delay(), 16385);
  }
  // A broadcast from the tag reaches every listening anchor.
  std::vector<Count> sinks(5);
  for (size_t i = 0; i < 5; ++i) {
    w.board(i).radio.SetEventSink(&sinks[i]);
    ASSERT_TRUE(w.board(i).radio.StartReceive(0).ok());
  }
  const uint8_t poll[6] = {0x41, 0x88, 1, 2, 3, 4};
  ASSERT_TRUE(tag->radio.Transmit(poll, sizeof poll, {}).ok());
  w.RunUntil(w.now_ps() + kPsPerMs);
  for (const Count& c : sinks) EXPECT_EQ(c.received, 1);
  EXPECT_EQ(w.counters().frames_sent, 1u);
  EXPECT_EQ(w.counters().frames_received, 5u);
  EXPECT_EQ(w.counters().collisions, 0u);
  for (size_t i = 0; i < 5; ++i) w.board(i).radio.SetEventSink(nullptr);
}

TEST(World, TimerOfSimClockFiresAtItsDeadline) {
  World w(PaperRoom());
  struct Sink : hal::TimerSink {
    World* w;
    int64_t fired_ps = -1;
    void OnTimer() override { fired_ps = w->now_ps(); }
  } sink;
  sink.w = &w;
  Board& b = w.board(0);
  b.clock.SetTimerSink(&sink);
  b.clock.SetTimer(5'000'000);  // 5 ms
  b.clock.SetTimer(3'000'000);  // replaces it
  w.RunUntil(10 * kPsPerMs);
  EXPECT_EQ(sink.fired_ps, 3 * kPsPerMs);
  b.clock.SetTimer(12'000'000);
  b.clock.CancelTimer();
  w.RunUntil(20 * kPsPerMs);
  EXPECT_EQ(sink.fired_ps, 3 * kPsPerMs);
}

TEST(World, WarehouseBuilds) {
  ScenarioOrError r = LoadScenario(std::string(UWB_SIM_SCENARIO_DIR) + "/warehouse.toml");
  ASSERT_TRUE(r.ok()) << r.error().ToString();
  World w(r.scenario());
  EXPECT_EQ(w.board_count(), r.scenario().anchors.size() + r.scenario().tags.size());
  EXPECT_EQ(w.board(0).radio.phy().channel, 9);
}

}  // namespace
}  // namespace uwb::sim
