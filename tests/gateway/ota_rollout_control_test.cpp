// Pause, resume and abort of a rollout end to end over real processes (issue 14; ota_site.h): the
// operator's POST /v1/rollouts/{id}:pause|resume|abort against a real uwbd and uwbsim site.
// What uwbd implements: pause sends no new offer and no OTA_APPLY (a board downloading finishes its
// download and waits ready; queued boards stay queued); resume applies the ready boards and offers
// the next ones; abort sends OTA_ABORT to every board not confirmed: a download or a ready image is
// dropped (the board stays on its version, rollout state failed "aborted ..."), a trial is rolled
// back at once (rolled_back), a confirmed board keeps the new version; the rollout ends aborted.
// Also the apply time the gateway sets (uwbctl rollout create --apply-at).
// Bounded: each case waits at most 30 s for any one step; measured 6.3 s, 0.8 s and 8.9 s on 2 cores.
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <string>
#include <thread>
#include <vector>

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

int64_t WallMs() {
  return std::chrono::duration_cast<std::chrono::milliseconds>(std::chrono::system_clock::now().time_since_epoch()).count();
}

// `uwbctl rollout create --apply-at +8`: the boards download and wait; the gateway sends OTA_APPLY
// with the time left as the reboot delay, and they reboot into 0.2.0 at that time, not before
// (K = 2: the tag and two anchors at the time, the other three anchors after them).
TEST(OtaRolloutControl, BoardsRebootAtTheApplyTimeTheGatewaySets) {
  const TempDir temp("uwbd-ota-ctl");
  OtaSite site(temp.path());
  ASSERT_NO_FATAL_FAILURE(site.Start());
  const int64_t image = site.AddImage("v020", OtaPayload("uwb-rtls 0.2.0 ", 4096), "0.2.0");
  ASSERT_GT(image, 0);
  std::string out;
  const int64_t asked = WallMs() + 8000;
  ASSERT_EQ(RunUwbctl("rollout create --image " + std::to_string(image) +
                          " --hardware 1 --waves 100% --max-failure-ratio 0 --max-anchors-down 2 --apply-at +8 --json " +
                          site.UwbctlServer(),
                      &out),
            0)
      << out;
  const json created = json::parse(out, nullptr, false);
  ASSERT_TRUE(created.is_object() && created.contains("id")) << out;
  const int64_t id = Int(created["id"]);
  const int64_t t = Int(created["apply_not_before_ms"]);
  EXPECT_NEAR(double(t), double(asked), 1000.0) << out;

  // Downloaded and waiting (or applied ahead, rebooting at t): nobody runs 0.2.0 before t.
  ASSERT_TRUE(WaitFor([&] {
    const json r = site.Rollout(id);
    return site.CountBoards(r, "BOARD_ROLLOUT_STATE_READY") + site.CountBoards(r, "BOARD_ROLLOUT_STATE_APPLYING") ==
           kOtaBoards;
  }, 5000)) << site.Rollout(id).dump(1) << site.Logs();
  ASSERT_LT(WallMs(), t - 1000) << "the downloads took too long for the check below";
  int checks = 0;
  while (WallMs() < t - 300) {
    const json r = site.Rollout(id);
    EXPECT_EQ(site.CountBoards(r, "BOARD_ROLLOUT_STATE_TRIAL") + site.CountBoards(r, "BOARD_ROLLOUT_STATE_SUCCEEDED"), 0)
        << r.dump(1);
    EXPECT_TRUE(site.AllOnVersion("0.1.0")) << site.Devices().dump(1);
    ++checks;
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  EXPECT_GT(checks, 3);
  EXPECT_EQ(site.CountBoards(site.Rollout(id), "BOARD_ROLLOUT_STATE_APPLYING"), 3) << "the tag and K = 2 anchors";

  ASSERT_TRUE(WaitFor([&] { return site.Rollout(id)["state"] == "ROLLOUT_STATE_COMPLETED"; }, 30000))
      << site.Rollout(id).dump(1) << site.Logs();
  EXPECT_TRUE(WaitFor([&] { return site.AllOnVersion("0.2.0"); }, 5000)) << site.Devices().dump(1);
  // Every board booted the new image at t or later; the first three within 2 s of it.
  const json ev = site.Events(id);
  std::vector<int64_t> trial_at;
  for (const auto& e : ev["events"]) {
    if (e["state"] == "trial") trial_at.push_back(Int(e["at_ms"]));
  }
  ASSERT_EQ(trial_at.size(), size_t(kOtaBoards)) << ev.dump(1);
  std::sort(trial_at.begin(), trial_at.end());
  EXPECT_GE(trial_at.front(), t) << "rebooted before the apply time";
  EXPECT_LE(trial_at[2], t + 2000) << ev.dump(1);
  std::fprintf(stderr, "apply time %lld; trial boots at +%lld .. +%lld ms\n", static_cast<long long>(t),
               static_cast<long long>(trial_at.front() - t), static_cast<long long>(trial_at.back() - t));
}

}  // namespace
}  // namespace uwb::testing
