// RolloutEngine over a real store, a clock moved by hand and boards that record commands.
#include "daemon/ota/rollout_engine.h"

#include <gtest/gtest.h>

#include <algorithm>

#include "daemon/ota/rollout_feed.h"
#include "daemon/ota/rollout_test_util.h"

namespace uwb {
namespace {

using ota_test::Command;
using ota_test::Harness;
using ota_test::OtaStat;
using BS = BoardOtaState;

bool HasEvent(const Harness& h, uint64_t device, const std::string& state, const std::string& detail_part = "") {
  return std::any_of(h.events.begin(), h.events.end(), [&](const RolloutEventRecord& e) {
    return e.device_id == device && e.state == state && e.detail.find(detail_part) != std::string::npos;
  });
}

TEST(RolloutEngine, WavesStartOnlyWhenThePreviousIsHealthy) {
  Harness h;
  h.AddBoards(20, "tag");
  auto r = h.engine->Create(h.Request("tag", "1,10%,100%"));
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_EQ(r->rollout.wave_count, 3u);
  const uint32_t id = r->rollout.id;
  // Wave 1: the first board only.
  EXPECT_EQ(h.boards.Count(Command::kOffer, 0x100), 1u);
  EXPECT_EQ(h.boards.Count(Command::kOffer, 0x101), 0u);
  h.Download(0x100);
  EXPECT_EQ(h.boards.Count(Command::kApply, 0x100), 1u);
  EXPECT_EQ(h.StateOf(id, 0x100), BS::kApplying);
  h.engine->Tick();
  EXPECT_EQ(h.boards.Count(Command::kOffer, 0x101), 0u) << "wave 2 started before wave 1 was confirmed";
  h.Confirm(0x100);
  EXPECT_EQ(h.StateOf(id, 0x100), BS::kSucceeded);
  // Wave 2: up to 10 % of 20 = 2 boards in all, so one more.
  EXPECT_EQ(h.boards.Count(Command::kOffer, 0x101), 1u);
  EXPECT_EQ(h.boards.Count(Command::kOffer, 0x102), 0u);
  h.Download(0x101);
  h.Confirm(0x101);
  // Wave 3: the other 18 at once.
  for (uint64_t d = 0x102; d < 0x100 + 20; ++d) EXPECT_EQ(h.boards.Count(Command::kOffer, d), 1u) << d;
  for (uint64_t d = 0x102; d < 0x100 + 20; ++d) {
    h.Download(d);
    h.Confirm(d);
  }
  auto done = h.engine->Get(id);
  EXPECT_EQ(done->rollout.state, RolloutState::kCompleted);
  EXPECT_TRUE(HasEvent(h, 0, "completed"));
  const auto waves = WavesOf(*done);
  ASSERT_EQ(waves.size(), 3u);
  EXPECT_EQ(waves[0].succeeded, 1u);
  EXPECT_EQ(waves[1].succeeded, 1u);
  EXPECT_EQ(waves[2].succeeded, 18u);
}

TEST(RolloutEngine, AWaveAboveTheFailureRatioHaltsTheRollout) {
  Harness h;
  h.AddBoards(12, "tag");
  RolloutRequest q = h.Request("tag", "2,100%");
  q.max_failure_ratio = 0.5;  // one failure of two is fine, the wave of 10 may lose 5
  auto r = h.engine->Create(q);
  ASSERT_TRUE(r.ok());
  const uint32_t id = r->rollout.id;
  h.engine->OnOtaStatus(0x100, OtaStat(v1::OTA_STATE_FAILED, 7, "1.0.0", v1::OTA_ERROR_SIGNATURE, "untrusted signer"));
  EXPECT_EQ(h.StateOf(id, 0x100), BS::kFailed);
  EXPECT_TRUE(HasEvent(h, 0x100, "failed", "signature: untrusted signer"));
  h.Download(0x101);
  h.Confirm(0x101);
  ASSERT_EQ(h.engine->Get(id)->rollout.state, RolloutState::kRunning);
  ASSERT_EQ(h.engine->Get(id)->rollout.current_wave, 1u);
  // Wave 2 (0x102..0x10b): 5 roll back (health check): still within 0.5.
  for (uint64_t d = 0x102; d < 0x102 + 5; ++d) {
    h.Download(d);
    h.engine->OnOtaStatus(d, OtaStat(v1::OTA_STATE_ROLLED_BACK, 7, "1.0.0", v1::OTA_ERROR_HEALTH_CHECK, "no ranging"));
  }
  h.Download(0x107);  // ready, and as a tag applied at once
  h.engine->OnOtaStatus(0x108, OtaStat(v1::OTA_STATE_DOWNLOADING, 7, "1.0.0"));
  EXPECT_EQ(h.engine->Get(id)->rollout.state, RolloutState::kRunning) << "5 of 10 is within 0.5";
  h.Download(0x109);
  h.engine->OnOtaStatus(0x109, OtaStat(v1::OTA_STATE_ROLLED_BACK, 7, "1.0.0", v1::OTA_ERROR_HEALTH_CHECK, "no ranging"));
  auto halted = h.engine->Get(id);
  EXPECT_EQ(halted->rollout.state, RolloutState::kHalted);
  EXPECT_NE(halted->rollout.reason.find("6 of 10"), std::string::npos) << halted->rollout.reason;
  EXPECT_TRUE(HasEvent(h, 0, "halted", "maximum failure ratio"));
  EXPECT_EQ(h.StateOf(id, 0x109), BS::kRolledBack);
  // 0x107 is applying and finishes its check; the downloads still going are aborted and queued
  // again; nothing new is offered or applied.
  EXPECT_EQ(h.StateOf(id, 0x107), BS::kApplying);
  EXPECT_EQ(h.StateOf(id, 0x108), BS::kQueued);
  EXPECT_EQ(h.boards.Count(Command::kAbort, 0x108), 1u);
  EXPECT_EQ(h.boards.Count(Command::kAbort, 0x10b), 1u);
  const size_t commands = h.boards.log.size();
  h.engine->Tick();
  h.Download(0x10a);
  EXPECT_EQ(h.boards.log.size(), commands);
  h.Confirm(0x107);
  EXPECT_EQ(h.StateOf(id, 0x107), BS::kSucceeded);
  EXPECT_EQ(h.engine->Get(id)->rollout.state, RolloutState::kHalted);
  EXPECT_FALSE(h.engine->Resume(id, "op").ok());
}

TEST(RolloutEngine, AtMostKAnchorsOfOneSiteDownAtOnce) {
  Harness h;
  h.AddBoards(4, "anchor", /*site=*/1);  // 0x100..0x103
  h.AddBoards(2, "anchor", /*site=*/2);  // 0x104..0x105
  RolloutRequest q = h.Request("anchor", "100%");
  q.max_anchors_down = 1;
  auto r = h.engine->Create(q);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  const uint32_t id = r->rollout.id;
  for (uint64_t d = 0x100; d <= 0x105; ++d) h.Download(d);
  const auto applying = [&](int64_t site) {
    int n = 0;
    for (const auto& b : h.Snap(id).boards) n += b.site_id == site && (b.state == BS::kApplying || b.state == BS::kTrial);
    return n;
  };
  EXPECT_EQ(applying(1), 1);
  EXPECT_EQ(applying(2), 1);
  EXPECT_EQ(h.StateOf(id, 0x101), BS::kReady);
  // Each confirmation lets the next anchor of that site go; never two at once.
  for (int step = 0; step < 3; ++step) {
    uint64_t down = 0;
    for (const auto& b : h.Snap(id).boards) {
      if (b.site_id == 1 && (b.state == BS::kApplying || b.state == BS::kTrial)) down = b.device_id;
    }
    ASSERT_NE(down, 0u);
    h.engine->OnBoardOnline(down, "2.0.0");  // rebooted into the trial image
    EXPECT_EQ(h.StateOf(id, down), BS::kTrial);
    EXPECT_EQ(applying(1), 1);
    h.engine->OnOtaStatus(down, OtaStat(v1::OTA_STATE_APPLIED, 7, "2.0.0"));
    EXPECT_EQ(applying(1), 1) << "step " << step;
  }
  // A failing anchor frees its slot too.
  for (const auto& b : h.Snap(id).boards) {
    if (b.site_id == 1 && b.state == BS::kApplying) {
      h.engine->OnOtaStatus(b.device_id, OtaStat(v1::OTA_STATE_ROLLED_BACK, 7, "1.0.0", v1::OTA_ERROR_RESET_IN_TRIAL));
    }
  }
  EXPECT_EQ(applying(1), 0);
}

TEST(RolloutEngine, KAnchorsAcrossRolloutsAndTagsUnlimited) {
  Harness h;
  h.AddBoards(5, "anchor", /*site=*/4);  // 0x100..0x104
  h.AddBoards(3, "tag");                 // 0x105..0x107
  RolloutRequest q = h.Request("anchor", "100%");
  q.target.kind = RolloutTargetKind::kBoards;
  q.target.boards = {0x100, 0x101, 0x102, 0x105, 0x106, 0x107};
  q.max_anchors_down = 2;
  auto r = h.engine->Create(q);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  RolloutRequest q2 = h.Request("anchor", "100%");
  q2.target.kind = RolloutTargetKind::kBoards;
  q2.target.boards = {0x103, 0x104};
  q2.max_anchors_down = 2;
  auto r2 = h.engine->Create(q2);
  ASSERT_TRUE(r2.ok()) << r2.status().ToString();
  for (uint64_t d = 0x100; d <= 0x107; ++d) h.Download(d);
  int anchors_down = 0, tags_applying = 0;
  for (uint32_t id : {r->rollout.id, r2->rollout.id}) {
    for (const auto& b : h.Snap(id).boards) {
      const bool down = b.state == BS::kApplying || b.state == BS::kTrial;
      anchors_down += b.anchor && down;
      tags_applying += !b.anchor && down;
    }
  }
  EXPECT_EQ(anchors_down, 2) << "two rollouts share the site's K = 2";
  EXPECT_EQ(tags_applying, 3);
  EXPECT_EQ(h.boards.Count(Command::kApply, 0x102), 0u);
  EXPECT_EQ(h.boards.Count(Command::kApply, 0x103), 0u);
  h.Confirm(0x100);
  EXPECT_EQ(h.boards.Count(Command::kApply, 0x102), 1u) << "the freed slot goes to the first rollout's next anchor";
}

// Anchors already down for reasons of their own (not heard for anchor_silent_ms, in a rollout or
// not) count against K: the engine does not reboot more anchors of that site while they are down.
TEST(RolloutEngine, AnchorsAlreadyDownCountAgainstK) {
  Harness h;
  h.AddBoards(4, "anchor", /*site=*/1);  // 0x100..0x103: the rollout's
  h.AddBoards(2, "anchor", /*site=*/1);  // 0x104, 0x105: not in it
  h.AddBoards(2, "anchor", /*site=*/2);  // 0x106, 0x107: another site, not in it
  h.silent = {0x104, 0x106, 0x107};      // off for reasons of their own
  RolloutRequest q = h.Request("anchor", "100%");
  q.target.kind = RolloutTargetKind::kBoards;
  q.target.boards = {0x100, 0x101, 0x102, 0x103};
  q.max_anchors_down = 2;
  auto r = h.engine->Create(q);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  const uint32_t id = r->rollout.id;
  const auto rebooting = [&] {
    int n = 0;
    for (const auto& b : h.Snap(id).boards) n += b.state == BS::kApplying || b.state == BS::kTrial;
    return n;
  };
  for (uint64_t d = 0x100; d <= 0x103; ++d) h.Download(d);
  EXPECT_EQ(rebooting(), 1) << "K = 2 and 0x104 is already down";
  EXPECT_EQ(h.boards.Count(Command::kApply, 0x100), 1u);
  // A second anchor of the site goes silent: nothing more goes down, not even when 0x100 confirms.
  h.silent.insert(0x105);
  h.clock.Advance(1000);
  h.engine->Tick();
  h.Confirm(0x100);
  EXPECT_EQ(rebooting(), 0) << "two anchors of site 1 are down already";
  h.clock.Advance(1000);
  h.engine->Tick();
  EXPECT_EQ(rebooting(), 0);
  // One comes back (heard again at the refresh): one slot. The other is heard through its own
  // Hello before the next refresh: two.
  h.silent.erase(0x104);
  h.engine->Tick();
  EXPECT_EQ(rebooting(), 1) << "0x105 is still down";
  h.silent.erase(0x105);
  h.engine->OnBoardOnline(0x105, "1.0.0");
  EXPECT_EQ(rebooting(), 2) << "nothing of site 1 down but the rollout's own";
  // A silent anchor counts for the others, never for itself, and its own report is news from it:
  // not down any more.
  Harness g;
  g.AddBoards(2, "anchor", 1);  // 0x100, 0x101
  g.silent = {0x100, 0x101};
  RolloutRequest one = g.Request("anchor", "100%");
  one.max_anchors_down = 1;
  auto r2 = g.engine->Create(one);
  ASSERT_TRUE(r2.ok());
  g.engine->OnOtaStatus(0x100, OtaStat(v1::OTA_STATE_READY, 7, "1.0.0"));
  EXPECT_EQ(g.boards.Count(Command::kApply, 0x100), 0u) << "0x101 is silent: 1 of 1 down";
  g.engine->OnOtaStatus(0x101, OtaStat(v1::OTA_STATE_DOWNLOADING, 7, "1.0.0"));
  EXPECT_EQ(g.boards.Count(Command::kApply, 0x100), 1u) << "0x101 is heard again";
}

// apply_not_before_ms = T: boards download and wait ready; from kApplyLeadMs before T they get
// OTA_APPLY with the time left as the reboot delay (all reboot at T); the anchors' K still holds,
// the next anchor goes (delay 0) when the first confirms; the apply timeout counts from the reboot.
TEST(RolloutEngine, ApplyTimeHoldsReadyBoardsAndRebootsThemAtThatTime) {
  Harness h;
  h.AddBoards(2, "tag");                 // 0x100, 0x101
  h.AddBoards(2, "anchor", /*site=*/1);  // 0x102, 0x103
  RolloutRequest q = h.Request("tag", "100%");
  q.target.kind = RolloutTargetKind::kBoards;
  q.target.boards = {0x100, 0x101, 0x102, 0x103};
  q.max_anchors_down = 1;
  q.apply_timeout_ms = 30'000;
  const int64_t t = h.clock.now().wall_ms() + 60'000;
  q.apply_not_before_ms = t;
  auto r = h.engine->Create(q);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  const uint32_t id = r->rollout.id;
  EXPECT_EQ(r->rollout.apply_not_before_ms, t);
  for (uint64_t d = 0x100; d <= 0x103; ++d) h.Download(d);
  for (uint64_t d = 0x100; d <= 0x103; ++d) EXPECT_EQ(h.StateOf(id, d), BS::kReady) << d;
  EXPECT_TRUE(HasEvent(h, 0x100, "ready", "waits for the apply time"));
  h.clock.Advance(49'000);  // T - 11 s
  h.engine->Tick();
  for (uint64_t d = 0x100; d <= 0x103; ++d) EXPECT_EQ(h.boards.Count(Command::kApply, d), 0u) << d;
  h.clock.Advance(2'000);  // T - 9 s: within kApplyLeadMs
  h.engine->Tick();
  std::map<uint64_t, uint32_t> delay;
  for (const Command& c : h.boards.log) {
    if (c.kind == Command::kApply) delay[c.device_id] = c.arg;
  }
  ASSERT_EQ(delay.size(), 3u) << "the tags and one anchor (K = 1)";
  EXPECT_EQ(delay[0x100], 9'000u);
  EXPECT_EQ(delay[0x101], 9'000u);
  EXPECT_EQ(delay[0x102], 9'000u);
  EXPECT_EQ(h.StateOf(id, 0x103), BS::kReady);
  // Not answered by a trial boot within kResendNs: sent again with the time left to T (3 s), not
  // the rollout's apply_delay_ms (0), which rebooted the boards 3 s early.
  h.clock.Advance(6'000);
  h.engine->Tick();
  ASSERT_EQ(h.boards.Count(Command::kApply, 0x100), 2u);
  for (const Command& c : h.boards.log) {
    if (c.kind == Command::kApply) delay[c.device_id] = c.arg;
  }
  EXPECT_EQ(delay[0x100], 3'000u);
  EXPECT_EQ(delay[0x102], 3'000u);
  // 35 s after the apply is 26 s after the reboot at T: within the 30 s apply timeout.
  h.clock.Advance(29'000);
  h.engine->Tick();
  EXPECT_EQ(h.StateOf(id, 0x100), BS::kApplying);
  h.Confirm(0x100);
  h.Confirm(0x101);
  h.Confirm(0x102);
  ASSERT_EQ(h.boards.Count(Command::kApply, 0x103), 1u);
  EXPECT_EQ(h.boards.log.back().kind, Command::kApply);
  EXPECT_EQ(h.boards.log.back().arg, 0u) << "T has passed: at once";
  // Durable: the time survives a reopen.
  h.Reopen();
  EXPECT_EQ(h.engine->Get(id)->rollout.apply_not_before_ms, t);
  // A halt cancels an apply whose reboot is still ahead (back to queued); without an apply time
  // the fixed apply_delay_ms is sent as before.
  Harness g;
  g.AddBoards(2, "tag");
  RolloutRequest hq = g.Request("tag", "100%");
  hq.max_failure_ratio = 0;
  hq.apply_not_before_ms = g.clock.now().wall_ms() + 5'000;
  auto r2 = g.engine->Create(hq);
  ASSERT_TRUE(r2.ok());
  g.Download(0x100);
  EXPECT_EQ(g.boards.Count(Command::kApply, 0x100), 1u);
  EXPECT_EQ(g.boards.log.back().arg, 5'000u);
  g.engine->OnOtaStatus(0x101, OtaStat(v1::OTA_STATE_FAILED, 7, "1.0.0", v1::OTA_ERROR_SIGNATURE));
  EXPECT_EQ(g.engine->Get(r2->rollout.id)->rollout.state, RolloutState::kHalted);
  EXPECT_EQ(g.StateOf(r2->rollout.id, 0x100), BS::kQueued);
  EXPECT_EQ(g.boards.Count(Command::kAbort, 0x100), 1u);
  EXPECT_TRUE(HasEvent(g, 0x100, "queued", "before this board rebooted"));
  Harness f;
  f.AddBoards(1, "tag");
  RolloutRequest fq = f.Request("tag", "100%");
  fq.apply_delay_ms = 1'500;
  ASSERT_TRUE(f.engine->Create(fq).ok());
  f.Download(0x100);
  ASSERT_EQ(f.boards.Count(Command::kApply, 0x100), 1u);
  EXPECT_EQ(f.boards.log.back().arg, 1'500u);
}

TEST(RolloutEngine, PauseStopsNewOffersAndAppliesResumeContinues) {
  Harness h;
  h.AddBoards(3, "tag");
  auto r = h.engine->Create(h.Request("tag", "1,100%"));
  const uint32_t id = r->rollout.id;
  ASSERT_TRUE(h.engine->Pause(id, "op").ok());
  EXPECT_EQ(h.engine->Get(id)->rollout.state, RolloutState::kPaused);
  h.Download(0x100);  // the download going on continues, but no apply while paused
  EXPECT_EQ(h.StateOf(id, 0x100), BS::kReady);
  EXPECT_EQ(h.boards.Count(Command::kApply, 0x100), 0u);
  ASSERT_TRUE(h.engine->Resume(id, "op").ok());
  EXPECT_EQ(h.boards.Count(Command::kApply, 0x100), 1u);
  h.Confirm(0x100);
  ASSERT_TRUE(h.engine->Pause(id, "op").ok());
  h.engine->Tick();
  EXPECT_EQ(h.boards.Count(Command::kOffer, 0x101), 1u) << "wave 2 began with the confirmation before the pause";
  EXPECT_TRUE(HasEvent(h, 0, "paused", "paused by op"));
  EXPECT_TRUE(HasEvent(h, 0, "running", "resumed by op"));
}

TEST(RolloutEngine, PendingRolloutWaitsForResume) {
  Harness h;
  h.AddBoards(2, "tag");
  RolloutRequest q = h.Request("tag", "100%");
  q.start = false;
  auto r = h.engine->Create(q);
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r->rollout.state, RolloutState::kPending);
  EXPECT_TRUE(h.boards.log.empty());
  ASSERT_TRUE(h.engine->Resume(r->rollout.id, "op").ok());
  EXPECT_EQ(h.boards.Count(Command::kOffer, 0x100), 1u);
  EXPECT_EQ(h.boards.Count(Command::kOffer, 0x101), 1u);
}

TEST(RolloutEngine, AbortRollsBackUnconfirmedBoards) {
  Harness h;
  h.AddBoards(4, "tag");
  auto r = h.engine->Create(h.Request("tag", "100%"));
  const uint32_t id = r->rollout.id;
  h.Download(0x100);
  h.Confirm(0x100);                          // confirmed: keeps the new image
  h.Download(0x101);
  h.engine->OnBoardOnline(0x101, "2.0.0");   // on trial
  h.Download(0x102);                         // applying, not rebooted yet
  h.engine->OnOtaStatus(0x103, OtaStat(v1::OTA_STATE_DOWNLOADING, 7, "1.0.0"));
  h.boards.log.clear();
  auto a = h.engine->Abort(id, "op");
  ASSERT_TRUE(a.ok());
  EXPECT_EQ(a->rollout.state, RolloutState::kAborted);
  EXPECT_EQ(h.boards.Count(Command::kAbort, 0x100), 0u);
  EXPECT_EQ(h.boards.Count(Command::kAbort, 0x101), 1u);
  EXPECT_EQ(h.boards.Count(Command::kAbort, 0x102), 1u);
  EXPECT_EQ(h.boards.Count(Command::kAbort, 0x103), 1u);
  EXPECT_EQ(h.StateOf(id, 0x103), BS::kFailed);
  EXPECT_EQ(h.StateOf(id, 0x101), BS::kTrial) << "waits for the board's report";
  h.engine->OnOtaStatus(0x101, OtaStat(v1::OTA_STATE_ROLLED_BACK, 7, "1.0.0", v1::OTA_ERROR_ABORTED));
  h.engine->OnOtaStatus(0x102, OtaStat(v1::OTA_STATE_IDLE, 0, "1.0.0"));
  EXPECT_EQ(h.StateOf(id, 0x101), BS::kRolledBack);
  EXPECT_EQ(h.StateOf(id, 0x102), BS::kRolledBack);
  EXPECT_EQ(h.StateOf(id, 0x100), BS::kSucceeded);
  EXPECT_TRUE(HasEvent(h, 0, "aborted", "aborted by op"));
  EXPECT_FALSE(h.engine->ImageInUse(7));
  EXPECT_FALSE(h.engine->Abort(id, "op").ok());
}

// The abort reached a board while it rebooted into its trial (no session: the command is dropped):
// when the board says it is on trial, it gets OTA_ABORT again and ends rolled back.
TEST(RolloutEngine, AnAbortLostInTheRebootIsSentAgainWhenTheBoardIsOnTrial) {
  Harness h;
  h.AddBoards(2, "tag");
  auto r = h.engine->Create(h.Request("tag", "100%"));
  const uint32_t id = r->rollout.id;
  h.Download(0x100);  // applying: rebooting
  h.Download(0x101);
  h.engine->OnBoardOnline(0x101, "2.0.0");
  h.engine->OnOtaStatus(0x101, OtaStat(v1::OTA_STATE_TRIAL, 7, "2.0.0"));
  ASSERT_TRUE(h.engine->Abort(id, "op").ok());
  EXPECT_EQ(h.boards.Count(Command::kAbort, 0x100), 1u);
  EXPECT_EQ(h.boards.Count(Command::kAbort, 0x101), 1u);
  h.engine->OnBoardOnline(0x100, "2.0.0");  // booted the trial image: the first abort was lost
  EXPECT_EQ(h.StateOf(id, 0x100), BS::kTrial);
  EXPECT_EQ(h.boards.Count(Command::kAbort, 0x100), 2u);
  h.engine->OnOtaStatus(0x100, OtaStat(v1::OTA_STATE_TRIAL, 7, "2.0.0"));
  EXPECT_EQ(h.boards.Count(Command::kAbort, 0x100), 3u);
  h.engine->OnOtaStatus(0x100, OtaStat(v1::OTA_STATE_ROLLED_BACK, 7, "1.0.0", v1::OTA_ERROR_ABORTED));
  EXPECT_EQ(h.StateOf(id, 0x100), BS::kRolledBack);
  h.engine->OnOtaStatus(0x100, OtaStat(v1::OTA_STATE_TRIAL, 7, "2.0.0"));  // stale: the board is done
  EXPECT_EQ(h.boards.Count(Command::kAbort, 0x100), 3u);
  // A board of a rollout that is not aborted is never aborted for being on trial.
  EXPECT_EQ(h.boards.Count(Command::kAbort, 0x101), 1u);
  Harness g;
  g.AddBoards(1, "tag");
  ASSERT_TRUE(g.engine->Create(g.Request("tag", "100%")).ok());
  g.Download(0x100);
  g.engine->OnBoardOnline(0x100, "2.0.0");
  g.engine->OnOtaStatus(0x100, OtaStat(v1::OTA_STATE_TRIAL, 7, "2.0.0"));
  EXPECT_EQ(g.boards.Count(Command::kAbort, 0x100), 0u);
}

// Paused with a board mid-download: it finishes (ready) but is not applied, the next wave is not
// offered; resume applies it; an abort then fails the downloads of the next wave (OTA_ABORT) and
// leaves the confirmed board alone.
TEST(RolloutEngine, PauseLetsADownloadFinishWithoutApplyingThenAbortStopsTheNextWave) {
  Harness h;
  h.AddBoards(4, "tag");
  auto r = h.engine->Create(h.Request("tag", "1,100%"));
  const uint32_t id = r->rollout.id;
  ASSERT_TRUE(h.engine->Pause(id, "op").ok());
  h.Download(0x100);
  h.clock.Advance(5'000);
  h.engine->Tick();
  EXPECT_EQ(h.StateOf(id, 0x100), BS::kReady);
  EXPECT_EQ(h.boards.Count(Command::kApply, 0x100), 0u);
  EXPECT_EQ(h.boards.Count(Command::kOffer, 0x101), 0u);
  ASSERT_TRUE(h.engine->Resume(id, "op").ok());
  EXPECT_EQ(h.boards.Count(Command::kApply, 0x100), 1u);
  h.Confirm(0x100);
  for (uint64_t d = 0x101; d <= 0x103; ++d) EXPECT_EQ(h.boards.Count(Command::kOffer, d), 1u);
  h.engine->OnOtaStatus(0x101, OtaStat(v1::OTA_STATE_DOWNLOADING, 7, "1.0.0"));
  h.engine->OnOtaStatus(0x102, OtaStat(v1::OTA_STATE_READY, 7, "1.0.0"));  // applied at once (a tag)
  ASSERT_TRUE(h.engine->Abort(id, "op").ok());
  EXPECT_EQ(h.boards.Count(Command::kAbort, 0x100), 0u);
  for (uint64_t d = 0x101; d <= 0x103; ++d) EXPECT_EQ(h.boards.Count(Command::kAbort, d), 1u) << d;
  EXPECT_EQ(h.StateOf(id, 0x101), BS::kFailed);
  EXPECT_EQ(h.StateOf(id, 0x103), BS::kFailed);
  EXPECT_EQ(h.StateOf(id, 0x102), BS::kApplying) << "waits for the board's report";
  // The apply was cancelled before the reset: the board dropped the image and runs 1.0.0.
  h.engine->OnOtaStatus(0x102, OtaStat(v1::OTA_STATE_FAILED, 7, "1.0.0", v1::OTA_ERROR_ABORTED, "aborted by the gateway"));
  EXPECT_EQ(h.StateOf(id, 0x102), BS::kFailed);
  EXPECT_EQ(h.StateOf(id, 0x100), BS::kSucceeded);
  EXPECT_TRUE(HasEvent(h, 0x101, "failed", "aborted by op before the apply"));
  EXPECT_TRUE(HasEvent(h, 0x102, "failed", "aborted"));
  EXPECT_TRUE(HasEvent(h, 0, "aborted", "aborted by op"));
  // Nothing more is sent for the aborted rollout.
  const size_t commands = h.boards.log.size();
  h.engine->OnBoardOnline(0x101, "1.0.0");
  h.engine->OnOtaStatus(0x103, OtaStat(v1::OTA_STATE_FAILED, 7, "1.0.0", v1::OTA_ERROR_DOWNLOAD));
  h.clock.Advance(60 * 60 * 1000);
  h.engine->Tick();
  EXPECT_EQ(h.boards.log.size(), commands);
}

TEST(RolloutEngine, BoardAlreadyOnTheVersionIsSkipped) {
  Harness h;
  h.AddBoards(2, "tag", 0, "2.0.0");  // 0x100, 0x101 already there
  h.AddBoards(1, "tag");              // 0x102
  auto r = h.engine->Create(h.Request("tag", "1,100%"));
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(h.StateOf(r->rollout.id, 0x100), BS::kSkipped);
  EXPECT_EQ(h.StateOf(r->rollout.id, 0x101), BS::kSkipped);
  EXPECT_EQ(h.boards.Count(Command::kOffer, 0x100), 0u);
  EXPECT_EQ(h.boards.Count(Command::kOffer, 0x102), 1u);
  EXPECT_EQ(r->rollout.wave_count, 1u) << "only one board to update";
  // A board that says (Hello) it is on the version before its turn is skipped too.
  Harness g;
  g.AddBoards(3, "tag");
  auto r2 = g.engine->Create(g.Request("tag", "1,100%"));
  g.engine->OnBoardOnline(0x102, "2.0.0");
  g.Download(0x100);
  g.Confirm(0x100);
  EXPECT_EQ(g.StateOf(r2->rollout.id, 0x102), BS::kSkipped);
  EXPECT_EQ(g.boards.Count(Command::kOffer, 0x102), 0u);
}

TEST(RolloutEngine, TimeoutsFailABoard) {
  Harness h;
  h.AddBoards(2, "tag");
  RolloutRequest q = h.Request("tag", "100%");
  q.download_timeout_ms = 60'000;
  q.apply_timeout_ms = 30'000;
  q.max_failure_ratio = 1.0;
  auto r = h.engine->Create(q);
  const uint32_t id = r->rollout.id;
  h.Download(0x101);  // applying at t=0
  h.clock.Advance(29'000);
  h.engine->Tick();
  EXPECT_EQ(h.StateOf(id, 0x101), BS::kApplying);
  h.clock.Advance(2'000);
  h.engine->Tick();
  EXPECT_EQ(h.StateOf(id, 0x101), BS::kFailed);
  EXPECT_EQ(h.boards.Count(Command::kAbort, 0x101), 1u);
  EXPECT_TRUE(HasEvent(h, 0x101, "failed", "not confirmed 30 s after the apply"));
  EXPECT_EQ(h.StateOf(id, 0x100), BS::kOffered);
  h.clock.Advance(30'000);
  h.engine->Tick();
  EXPECT_EQ(h.StateOf(id, 0x100), BS::kFailed);
  EXPECT_TRUE(HasEvent(h, 0x100, "failed", "no verified image 60 s after the offer"));
  EXPECT_EQ(h.engine->Get(id)->rollout.state, RolloutState::kCompleted) << "ratio 1.0 tolerates every failure";
}

// A lost offer or OTA_APPLY (lossy link): a board still OFFERED or APPLYING gets it again every
// kResendNs, and the timeouts still count from the first one.
// A resent OTA_APPLY keeps the first one's reboot time: it carries the delay left of it, for
// apply_delay_ms and for an apply time alike (a resend with the full delay would move the reboot
// later; one with apply_delay_ms = 0 under an apply time would reboot the board at once).
TEST(RolloutEngine, AResentApplyCarriesTheDelayLeftOfTheFirst) {
  Harness h;
  h.AddBoards(1, "tag");
  RolloutRequest q = h.Request("tag", "100%");
  q.apply_delay_ms = 9'000;
  q.apply_timeout_ms = 60'000;
  auto r = h.engine->Create(q);
  ASSERT_TRUE(r.ok());
  h.Download(0x100);
  ASSERT_EQ(h.boards.Count(Command::kApply, 0x100), 1u);
  EXPECT_EQ(h.boards.log.back().arg, 9'000u);
  h.clock.Advance(6'000);
  h.engine->Tick();
  ASSERT_EQ(h.boards.Count(Command::kApply, 0x100), 2u);
  EXPECT_EQ(h.boards.log.back().arg, 3'000u) << "the reboot stays 9 s after the first OTA_APPLY";
  h.clock.Advance(6'000);
  h.engine->Tick();
  ASSERT_EQ(h.boards.Count(Command::kApply, 0x100), 3u);
  EXPECT_EQ(h.boards.log.back().arg, 0u) << "past the reboot time: now";
}

TEST(RolloutEngine, AnUnansweredOfferOrApplyIsSentAgain) {
  Harness h;
  h.AddBoards(2, "tag");
  RolloutRequest q = h.Request("tag", "100%");
  q.download_timeout_ms = 60'000;
  q.apply_timeout_ms = 30'000;
  q.max_failure_ratio = 1.0;
  auto r = h.engine->Create(q);
  const uint32_t id = r->rollout.id;
  EXPECT_EQ(h.boards.Count(Command::kOffer, 0x100), 1u);
  h.Download(0x101);  // applying at t=0
  EXPECT_EQ(h.boards.Count(Command::kApply, 0x101), 1u);
  h.clock.Advance(4'000);
  h.engine->Tick();
  EXPECT_EQ(h.boards.Count(Command::kOffer, 0x100), 1u) << "not before kResendNs";
  EXPECT_EQ(h.boards.Count(Command::kApply, 0x101), 1u);
  h.clock.Advance(2'000);
  h.engine->Tick();
  EXPECT_EQ(h.boards.Count(Command::kOffer, 0x100), 2u);
  EXPECT_EQ(h.boards.Count(Command::kApply, 0x101), 2u);
  h.engine->Tick();
  EXPECT_EQ(h.boards.Count(Command::kOffer, 0x100), 2u) << "one resend per kResendNs";
  // Answered: no more resends.
  h.engine->OnOtaStatus(0x100, OtaStat(v1::OTA_STATE_DOWNLOADING, 7, "1.0.0"));
  h.engine->OnBoardOnline(0x101, "2.0.0");  // booted the image: on trial
  EXPECT_EQ(h.StateOf(id, 0x101), BS::kTrial);
  h.clock.Advance(10'000);
  h.engine->Tick();
  EXPECT_EQ(h.boards.Count(Command::kOffer, 0x100), 2u);
  EXPECT_EQ(h.boards.Count(Command::kApply, 0x101), 2u);
  // The timeouts count from the first apply / offer: 31 s and 61 s after them.
  h.clock.Advance(15'000);
  h.engine->Tick();
  EXPECT_EQ(h.StateOf(id, 0x101), BS::kFailed);
  h.clock.Advance(30'000);
  h.engine->Tick();
  EXPECT_EQ(h.StateOf(id, 0x100), BS::kFailed);
}

TEST(RolloutEngine, RebootedMidDownloadIsOfferedAgain) {
  Harness h;
  h.AddBoards(1, "tag");
  auto r = h.engine->Create(h.Request("tag", "100%"));
  h.engine->OnOtaStatus(0x100, OtaStat(v1::OTA_STATE_DOWNLOADING, 7, "1.0.0"));
  EXPECT_EQ(h.boards.Count(Command::kOffer, 0x100), 1u);
  h.engine->OnBoardOnline(0x100, "1.0.0");  // new session after a reset
  EXPECT_EQ(h.boards.Count(Command::kOffer, 0x100), 2u);
  EXPECT_EQ(h.StateOf(r->rollout.id, 0x100), BS::kDownloading);
  h.Download(0x100);
  h.Confirm(0x100);
  EXPECT_EQ(h.engine->Get(r->rollout.id)->rollout.state, RolloutState::kCompleted);
}

TEST(RolloutEngine, UplinksFeedTheEngine) {
  Harness h;
  h.AddBoards(1, "tag");
  auto r = h.engine->Create(h.Request("tag", "100%"));
  v1::UplinkMessage up;
  *up.mutable_ota_status() = OtaStat(v1::OTA_STATE_READY, 7, "1.0.0");
  EXPECT_TRUE(FeedRolloutEngine(*h.engine, 0x100, up));
  EXPECT_EQ(h.StateOf(r->rollout.id, 0x100), BS::kApplying);
  up.mutable_hello()->set_firmware_version("2.0.0");
  EXPECT_TRUE(FeedRolloutEngine(*h.engine, 0x100, up));
  EXPECT_EQ(h.StateOf(r->rollout.id, 0x100), BS::kTrial);
  up.mutable_heartbeat();
  EXPECT_FALSE(FeedRolloutEngine(*h.engine, 0x100, up));
}

TEST(RolloutEngine, StatusOfAnotherImageIsIgnoredAndBadRequestsNameTheField) {
  Harness h;
  h.AddBoards(2, "tag");
  auto r = h.engine->Create(h.Request("tag", "100%"));
  h.engine->OnOtaStatus(0x100, OtaStat(v1::OTA_STATE_FAILED, 9, "1.0.0", v1::OTA_ERROR_HASH_MISMATCH));
  EXPECT_EQ(h.StateOf(r->rollout.id, 0x100), BS::kOffered);
  EXPECT_TRUE(h.engine->ImageInUse(7));
  EXPECT_FALSE(h.engine->ImageInUse(9));

  RolloutRequest bad = h.Request("tag", "0,100%");
  auto e = h.engine->Create(bad);
  EXPECT_EQ(e.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(std::string(e.status().message()).find("waves[0]"), std::string::npos) << e.status().message();
  bad = h.Request("tag");
  bad.image_id = 8;
  EXPECT_EQ(h.engine->Create(bad).status().code(), StatusCode::kNotFound);
  bad = h.Request("tag");
  auto busy = h.engine->Create(bad);
  EXPECT_EQ(busy.status().code(), StatusCode::kFailedPrecondition) << "boards are in rollout 1";
  // Also a board only queued in a later wave of a running rollout is taken.
  Harness w;
  w.AddBoards(3, "tag");
  ASSERT_TRUE(w.engine->Create(w.Request("tag", "1,100%")).ok());
  RolloutRequest one = w.Request("tag");
  one.target.kind = RolloutTargetKind::kBoards;
  one.target.boards = {0x102};
  auto taken = w.engine->Create(one);
  EXPECT_EQ(taken.status().code(), StatusCode::kFailedPrecondition);
  EXPECT_NE(std::string(taken.status().message()).find("queued in rollout 1"), std::string::npos) << taken.status().message();
  ASSERT_TRUE(w.engine->Abort(1, "op").ok());
  EXPECT_TRUE(w.engine->Create(one).ok()) << "free once the first rollout is aborted";
  bad.target.kind = RolloutTargetKind::kBoards;
  bad.target.boards = {0x999};
  EXPECT_EQ(h.engine->Create(bad).status().code(), StatusCode::kNotFound);
}

TEST(RolloutEngine, AStalledDownloadIsOfferedAgainAndOnlyOtherFailuresAreFinal) {
  Harness h;
  h.AddBoards(2, "tag");
  auto r = h.engine->Create(h.Request("tag", "100%"));
  ASSERT_TRUE(r.ok());
  const uint32_t id = r->rollout.id;
  ASSERT_EQ(h.boards.Count(Command::kOffer, 0x100), 1u);
  h.engine->OnOtaStatus(0x100, OtaStat(v1::OTA_STATE_DOWNLOADING, 7, "1.0.0"));
  // No chunk for 8 windows: the board gives up for now, keeping what it has.
  h.engine->OnOtaStatus(0x100, OtaStat(v1::OTA_STATE_FAILED, 7, "1.0.0", v1::OTA_ERROR_DOWNLOAD, "no chunk for 8 windows"));
  EXPECT_EQ(h.boards.Count(Command::kOffer, 0x100), 2u);
  EXPECT_NE(h.StateOf(id, 0x100), BS::kFailed);
  h.Download(0x100);
  EXPECT_EQ(h.StateOf(id, 0x100), BS::kApplying);  // ready, and the apply went out
  // A hash mismatch is final.
  h.engine->OnOtaStatus(0x101, OtaStat(v1::OTA_STATE_FAILED, 7, "1.0.0", v1::OTA_ERROR_HASH_MISMATCH, "read back"));
  EXPECT_EQ(h.StateOf(id, 0x101), BS::kFailed);
  EXPECT_EQ(h.boards.Count(Command::kOffer, 0x101), 1u);
}

}  // namespace
}  // namespace uwb
