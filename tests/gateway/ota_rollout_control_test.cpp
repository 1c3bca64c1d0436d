// Pause, resume and abort of a rollout end to end over real processes (issue 14; ota_site.h): the
// operator's POST /v1/rollouts/{id}:pause|resume|abort against a real uwbd and uwbsim site.
// What uwbd implements: pause sends no new offer and no OTA_APPLY (a board downloading finishes its
// download and waits ready; queued boards stay queued); resume applies the ready boards and offers
// the next ones; abort sends OTA_ABORT to every board not confirmed: a download or a ready image is
// dropped (the board stays on its version, rollout state failed "aborted ..."), a trial is rolled
// back at once (rolled_back), a confirmed board keeps the new version; the rollout ends aborted.
// Bounded: each case waits at most 20 s for any one step.
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <chrono>
#include <string>
#include <thread>

#include "tests/gateway/ota_site.h"

namespace uwb::testing {
namespace {

using nlohmann::json;

std::string StateOf(const json& rollout, const std::string& board_id) {
  for (const auto& b : rollout["boards"]) {
    if (b["board_id"] == board_id) return b["state"];
  }
  return "";
}

int CountEvents(const json& events, const std::string& state, const std::string& detail_part = "") {
  int n = 0;
  for (const auto& e : events["events"]) {
    n += e["state"] == state && e["detail"].get<std::string>().find(detail_part) != std::string::npos;
  }
  return n;
}

// Waves "1,100%", 32 KiB at 16 KiB/s per board (about 2 s): paused right after it is made, the
// first board finishes its download and is not applied, nobody else is offered; resumed, the first
// board is applied and confirmed and the second wave starts; aborted while that wave downloads, its
// boards drop the download and stay on 0.1.0, the first keeps 0.2.0.
TEST(OtaRolloutControl, PauseHoldsTheApplyResumeContinuesAbortStopsTheDownloads) {
  const TempDir temp("uwbd-ota-ctl");
  OtaSite site(temp.path(), {{"--ota-board-rate-bytes-per-s", "16384"}, 64, 3});
  ASSERT_NO_FATAL_FAILURE(site.Start());
  const std::string payload = OtaPayload("uwb-rtls 0.2.0 ", 32 * 1024);
  const int64_t image = site.AddImage("v020", payload, "0.2.0");
  ASSERT_GT(image, 0);
  const int64_t id = site.CreateRollout(image, 0.0, {{"waves", "1,100%"}});
  ASSERT_GT(id, 0);
  auto [pcode, paused] = site.Act(id, "pause");
  ASSERT_EQ(pcode, 200) << paused.dump();
  EXPECT_EQ(paused["state"], "ROLLOUT_STATE_PAUSED");

  // The wave-1 board: which one the plan put first.
  std::string first;
  for (const auto& b : paused["boards"]) {
    if (Int(b["wave"]) == 1) first = b["board_id"];
  }
  ASSERT_FALSE(first.empty()) << paused.dump(1);
  ASSERT_TRUE(WaitFor([&] { return StateOf(site.Rollout(id), first) == "BOARD_ROLLOUT_STATE_READY"; }, 20000))
      << site.Rollout(id).dump(1) << site.Logs();
  std::this_thread::sleep_for(std::chrono::milliseconds(1500));  // rollout ticks: still nothing applied
  json r = site.Rollout(id);
  EXPECT_EQ(StateOf(r, first), "BOARD_ROLLOUT_STATE_READY") << r.dump(1);
  EXPECT_EQ(site.CountBoards(r, "BOARD_ROLLOUT_STATE_QUEUED"), kOtaBoards - 1) << "paused: no new offers";
  EXPECT_TRUE(site.AllOnVersion("0.1.0")) << site.Devices().dump(1);
  EXPECT_EQ(CountEvents(site.Events(id), "applying"), 0);

  auto [rcode, resumed] = site.Act(id, "resume");
  ASSERT_EQ(rcode, 200) << resumed.dump();
  EXPECT_EQ(resumed["state"], "ROLLOUT_STATE_RUNNING");
  ASSERT_TRUE(WaitFor([&] {
    const json x = site.Rollout(id);
    return StateOf(x, first) == "BOARD_ROLLOUT_STATE_SUCCEEDED" &&
           site.CountBoards(x, "BOARD_ROLLOUT_STATE_DOWNLOADING") == kOtaBoards - 1;
  }, 20000)) << site.Rollout(id).dump(1) << site.Logs();

  auto [acode, aborted] = site.Act(id, "abort");
  ASSERT_EQ(acode, 200) << aborted.dump();
  EXPECT_EQ(aborted["state"], "ROLLOUT_STATE_ABORTED");
  r = site.Rollout(id);
  EXPECT_EQ(StateOf(r, first), "BOARD_ROLLOUT_STATE_SUCCEEDED");
  for (const auto& b : r["boards"]) {
    if (b["board_id"] == first) continue;
    EXPECT_EQ(b["state"], "BOARD_ROLLOUT_STATE_FAILED") << b.dump();
    EXPECT_NE(b["reason"].get<std::string>().find("aborted by"), std::string::npos) << b.dump();
  }
  // The boards dropped their downloads: no image byte is sent any more.
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  const double sent = site.Metric("uwbd_ota_chunk_bytes_sent_total");
  std::this_thread::sleep_for(std::chrono::milliseconds(1500));
  EXPECT_EQ(site.Metric("uwbd_ota_chunk_bytes_sent_total"), sent);
  const json devices = site.Devices();
  for (const auto& d : devices["devices"]) {
    EXPECT_EQ(d["firmware_version"], d["id"] == first ? "0.2.0" : "0.1.0") << d.dump();
  }
  const json ev = site.Events(id);
  EXPECT_EQ(CountEvents(ev, "paused", "paused by"), 1) << ev.dump(1);
  EXPECT_EQ(CountEvents(ev, "running", "resumed by"), 1) << ev.dump(1);
  EXPECT_EQ(CountEvents(ev, "aborted", "aborted by"), 1) << ev.dump(1);
  EXPECT_EQ(CountEvents(ev, "failed", "aborted by"), kOtaBoards - 1) << ev.dump(1);
  EXPECT_EQ(site.Rollout(id)["state"], "ROLLOUT_STATE_ABORTED");
  auto [again, _] = site.Act(id, "resume");
  EXPECT_EQ(again, 412) << "an aborted rollout cannot be resumed";
}

// An image whose radio does not come up (uwbsim's UWBSIM:NO-RADIO) never passes its health check
// (20 s here): with K = 2, the tag and two anchors sit on trial and three anchors wait ready. The
// abort rolls the trial boards back at once (OTA_ABORT: ROLLED_BACK ABORTED, reboot into 0.1.0) and
// drops the ready images; every board ends on 0.1.0.
TEST(OtaRolloutControl, AbortRollsBackTheBoardsOnTrial) {
  const TempDir temp("uwbd-ota-ctl");
  OtaSite site(temp.path(), {{}, 16, 20});
  ASSERT_NO_FATAL_FAILURE(site.Start());
  const int64_t image = site.AddImage("bad", OtaPayload("UWBSIM:NO-RADIO ", 4096), "0.3.0");
  ASSERT_GT(image, 0);
  const int64_t id = site.CreateRollout(image, 1.0, {{"waves", "100%"}, {"max_anchors_down", 2}, {"apply_timeout_s", 60}});
  ASSERT_GT(id, 0);
  ASSERT_TRUE(WaitFor([&] {
    const json x = site.Rollout(id);
    return site.CountBoards(x, "BOARD_ROLLOUT_STATE_TRIAL") == 3 && site.CountBoards(x, "BOARD_ROLLOUT_STATE_READY") == 3;
  }, 20000)) << site.Rollout(id).dump(1) << site.Logs();
  const json before = site.Rollout(id);

  auto [acode, aborted] = site.Act(id, "abort");
  ASSERT_EQ(acode, 200) << aborted.dump();
  EXPECT_EQ(aborted["state"], "ROLLOUT_STATE_ABORTED");
  ASSERT_TRUE(WaitFor([&] { return site.CountBoards(site.Rollout(id), "BOARD_ROLLOUT_STATE_ROLLED_BACK") == 3; }, 15000))
      << site.Rollout(id).dump(1) << site.Logs();
  const json r = site.Rollout(id);
  EXPECT_EQ(r["state"], "ROLLOUT_STATE_ABORTED");
  for (const auto& b : r["boards"]) {
    const std::string was = StateOf(before, b["board_id"]);
    if (was == "BOARD_ROLLOUT_STATE_TRIAL") {
      EXPECT_EQ(b["state"], "BOARD_ROLLOUT_STATE_ROLLED_BACK") << b.dump();
      EXPECT_NE(b["reason"].get<std::string>().find("aborted"), std::string::npos) << b.dump();
    } else {
      EXPECT_EQ(b["state"], "BOARD_ROLLOUT_STATE_FAILED") << b.dump();
      EXPECT_NE(b["reason"].get<std::string>().find("before the apply"), std::string::npos) << b.dump();
    }
  }
  EXPECT_TRUE(WaitFor([&] { return site.AllOnVersion("0.1.0"); }, 10000)) << site.Devices().dump(1);
  const json ev = site.Events(id);
  EXPECT_EQ(CountEvents(ev, "aborted", "aborted by"), 1) << ev.dump(1);
  EXPECT_EQ(CountEvents(ev, "rolled_back", "aborted"), 3) << ev.dump(1);
}

}  // namespace
}  // namespace uwb::testing
