// Rollouts survive a kill -9 of uwbd: a child process runs the engine on a real SQLite file and is
// killed with SIGKILL mid-rollout (no shutdown of any kind); the parent reopens the file and the
// rollout continues where it was.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include "daemon/ota/rollout_test_util.h"

namespace uwb {
namespace {

using ota_test::Command;
using ota_test::Harness;
using ota_test::OtaStat;
using BS = BoardOtaState;

TEST(RolloutDurability, KillNineMidRolloutResumesAfterRestart) {
  Harness h;
  h.AddBoards(6, "tag");  // 0x100..0x105
  h.engine.reset();
  h.store.reset();
  const pid_t child = ::fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    h.Reopen();
    RolloutRequest q = h.Request("tag", "1,100%");
    q.max_failure_ratio = 0.25;  // 1 failure in the wave of 5 is within
    auto r = h.engine->Create(q);
    if (!r.ok() || r->rollout.id != 1) ::_exit(3);
    h.Download(0x100);
    h.Confirm(0x100);  // wave 2 starts: 0x101..0x105 offered
    h.engine->OnOtaStatus(0x101, OtaStat(v1::OTA_STATE_DOWNLOADING, 7, "1.0.0"));
    h.Download(0x102);                        // applying
    h.Download(0x103);
    h.engine->OnBoardOnline(0x103, "2.0.0");  // trial
    h.engine->OnOtaStatus(0x104, OtaStat(v1::OTA_STATE_FAILED, 7, "1.0.0", v1::OTA_ERROR_ANTI_ROLLBACK, "security 2 < 3"));
    ::kill(::getpid(), SIGKILL);
    ::_exit(4);
  }
  int status = 0;
  ASSERT_EQ(::waitpid(child, &status, 0), child);
  ASSERT_TRUE(WIFSIGNALED(status)) << "child exited with " << WEXITSTATUS(status);
  ASSERT_EQ(WTERMSIG(status), SIGKILL);

  h.Reopen();
  auto r = h.engine->Get(1);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_EQ(r->rollout.state, RolloutState::kRunning);
  EXPECT_EQ(r->rollout.current_wave, 1u);
  EXPECT_EQ(h.StateOf(1, 0x100), BS::kSucceeded);
  EXPECT_EQ(h.StateOf(1, 0x101), BS::kDownloading);
  EXPECT_EQ(h.StateOf(1, 0x102), BS::kApplying);
  EXPECT_EQ(h.StateOf(1, 0x103), BS::kTrial);
  EXPECT_EQ(h.StateOf(1, 0x104), BS::kFailed);
  EXPECT_EQ(h.StateOf(1, 0x105), BS::kOffered);
  for (const auto& b : r->boards) {
    if (b.device_id == 0x104) {
      EXPECT_EQ(b.reason, "anti_rollback: security 2 < 3");
    }
  }
  // Boards mid-download are offered again (they resume by image id); nobody else is.
  EXPECT_EQ(h.boards.Count(Command::kOffer, 0x101), 1u);
  EXPECT_EQ(h.boards.Count(Command::kOffer, 0x105), 1u);
  EXPECT_EQ(h.boards.Count(Command::kOffer, 0x102), 0u);
  EXPECT_EQ(h.boards.log.size(), 2u);
  EXPECT_TRUE(h.engine->ImageInUse(7));
  EXPECT_TRUE(*h.store->RolloutUsesImage(7));
  EXPECT_FALSE(*h.store->RolloutUsesImage(8));
  // The events from before the kill are in SQLite.
  auto events = h.store->RolloutEvents(1, 0, 1000);
  ASSERT_TRUE(events.ok());
  bool saw_failed = false;
  for (const auto& e : *events) saw_failed |= e.device_id == 0x104 && e.state == "failed";
  EXPECT_TRUE(saw_failed);
  const size_t before = events->size();
  EXPECT_GE(before, 12u);

  // The board whose apply was lost with the old process says READY: it is applied again.
  h.engine->OnOtaStatus(0x102, OtaStat(v1::OTA_STATE_READY, 7, "1.0.0"));
  EXPECT_EQ(h.boards.Count(Command::kApply, 0x102), 1u);
  for (uint64_t d : {0x101, 0x105}) h.Download(d);
  for (uint64_t d : {0x101, 0x102, 0x103, 0x105}) h.Confirm(d);
  EXPECT_EQ(h.engine->Get(1)->rollout.state, RolloutState::kCompleted);  // 1 of 5 failed <= 0.25
  EXPECT_FALSE(h.engine->ImageInUse(7));
  EXPECT_FALSE(*h.store->RolloutUsesImage(7));
}

// The engine's timers are not stored: a reopened engine starts the download and apply timeouts
// again from the reopen (a board is never failed for the time uwbd was down), and they still fire.
TEST(RolloutDurability, TimeoutsRestartFromTheReopenAndStillFire) {
  Harness h;
  h.AddBoards(3, "tag");  // 0x100..0x102
  RolloutRequest q = h.Request("tag", "100%");
  q.download_timeout_ms = 60'000;
  q.apply_timeout_ms = 30'000;
  q.max_failure_ratio = 1.0;
  auto r = h.engine->Create(q);
  ASSERT_TRUE(r.ok());
  const uint32_t id = r->rollout.id;
  h.engine->OnOtaStatus(0x100, OtaStat(v1::OTA_STATE_DOWNLOADING, 7, "1.0.0"));
  h.Download(0x101);  // applying
  h.clock.Advance(25'000);
  h.Reopen();  // no shutdown of the old engine
  h.clock.Advance(20'000);  // 45 s after the apply, 20 s after the reopen
  h.engine->Tick();
  EXPECT_EQ(h.StateOf(id, 0x101), BS::kApplying);
  h.clock.Advance(11'000);
  h.engine->Tick();
  EXPECT_EQ(h.StateOf(id, 0x101), BS::kFailed);
  EXPECT_EQ(h.boards.Count(Command::kAbort, 0x101), 1u);
  EXPECT_EQ(h.StateOf(id, 0x100), BS::kDownloading);  // 86 s after the offer, 31 s after the reopen
  h.clock.Advance(30'000);
  h.engine->Tick();
  EXPECT_EQ(h.StateOf(id, 0x100), BS::kFailed);
  EXPECT_EQ(h.StateOf(id, 0x102), BS::kFailed);
  EXPECT_EQ(h.engine->Get(id)->rollout.state, RolloutState::kCompleted);
}

TEST(RolloutDurability, ReopenWithoutShutdownKeepsPausedAndHaltedStates) {
  Harness h;
  h.AddBoards(3, "tag");
  auto a = h.engine->Create(h.Request("tag", "100%"));
  ASSERT_TRUE(h.engine->Pause(a->rollout.id, "op").ok());
  h.Reopen();
  EXPECT_EQ(h.engine->Get(a->rollout.id)->rollout.state, RolloutState::kPaused);
  ASSERT_TRUE(h.engine->Resume(a->rollout.id, "op").ok());
  auto stored = h.store->ListRollouts();
  ASSERT_TRUE(stored.ok());
  ASSERT_EQ(stored->size(), 1u);
  EXPECT_EQ((*stored)[0].rollout.state, RolloutState::kRunning);
  EXPECT_EQ((*stored)[0].rollout.waves.size(), 1u);
  EXPECT_EQ((*stored)[0].rollout.target.value, "tag");
}

}  // namespace
}  // namespace uwb
