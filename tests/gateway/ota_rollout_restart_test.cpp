// A uwbd kill -9 during a rollout, which resumes after restart (issue 14, "Tests"), over real
// processes (ota_site.h): uwbd is killed with SIGKILL (no shutdown of any kind) while every board
// downloads, or while boards are rebooting into / on trial with the new image, and started again on
// the same state directory and UDP port. The reloaded engine continues the rollout from SQLite (its
// timers restart), the boards come back into sessions with the new uwbd, resume their downloads
// from the bytes they have stored, and the rollout completes with every board on the new version.
// Bounded: each case waits at most 40 s for its rollout; measured 7.8 s and 2.0 s on 2 cores.
#include <signal.h>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cstdio>
#include <string>

#include "tests/gateway/ota_site.h"

namespace uwb::testing {
namespace {

using nlohmann::json;

// Every board of the rollout succeeded, from 0.1.0, and every device reports 0.2.0.
void ExpectAllSucceeded(OtaSite& site, const json& r) {
  ASSERT_EQ(r["boards"].size(), size_t(kOtaBoards)) << r.dump(1);
  for (const auto& b : r["boards"]) {
    EXPECT_EQ(b["state"], "BOARD_ROLLOUT_STATE_SUCCEEDED") << b.dump();
    EXPECT_EQ(b["from_version"], "0.1.0") << b.dump();
  }
  EXPECT_TRUE(WaitFor([&] { return site.AllOnVersion("0.2.0"); }, 5000)) << site.Devices().dump(1);
}

// Killed while all six boards are half way through a 48 KiB image (8 KiB/s per board: about 6 s
// each): after the restart every board is offered again when its new session starts, asks for the
// rest from the bytes it has persisted, and the new uwbd sends only what was missing.
TEST(OtaRolloutRestart, KillNineMidDownloadResumesFromWhatTheBoardsHave) {
  const TempDir temp("uwbd-ota-kill");
  OtaSite site(temp.path(), {{"--ota-board-rate-bytes-per-s", "8192"}, 64, 3});
  ASSERT_NO_FATAL_FAILURE(site.Start());
  const std::string payload = OtaPayload("uwb-rtls 0.2.0 ", 48 * 1024);
  const int64_t image = site.AddImage("v020", payload, "0.2.0");
  ASSERT_GT(image, 0);
  const double image_bytes = double(payload.size() + 160);  // the header, then the payload
  const int64_t id = site.CreateRollout(image, 0.0, {{"waves", "100%"}, {"download_timeout_s", 40}});
  ASSERT_GT(id, 0);

  // Every board downloading, at least two 8 KiB windows each sent, none verified yet.
  double sent_before = 0;
  ASSERT_TRUE(WaitFor([&] {
    const json r = site.Rollout(id);
    sent_before = site.Metric("uwbd_ota_chunk_bytes_sent_total");
    return site.CountBoards(r, "BOARD_ROLLOUT_STATE_DOWNLOADING") == kOtaBoards && sent_before >= kOtaBoards * 16384.0;
  }, 20000)) << site.Rollout(id).dump(1) << site.Logs();
  ASSERT_LT(sent_before, kOtaBoards * image_bytes * 0.8) << "too late: the downloads are nearly done";
  ASSERT_NO_FATAL_FAILURE(site.RestartUwbd(SIGKILL));

  // The reloaded rollout, as it was stored before the kill.
  const json reloaded = site.Rollout(id);
  EXPECT_EQ(reloaded["state"], "ROLLOUT_STATE_RUNNING") << reloaded.dump(1);
  const bool done = WaitFor([&] { return site.Rollout(id)["state"] == "ROLLOUT_STATE_COMPLETED"; }, 40000);
  const json r = site.Rollout(id);
  ASSERT_TRUE(done) << r.dump(1) << site.Logs();
  ExpectAllSucceeded(site, r);
  // The boards resumed: the new uwbd sent at most the part each board had not persisted (a window
  // in flight at the kill, 8 KiB, is sent again).
  const double sent_after = site.Metric("uwbd_ota_chunk_bytes_sent_total");
  std::fprintf(stderr, "image %.0f B x %d boards; sent before the kill %.0f B, after the restart %.0f B\n", image_bytes,
               kOtaBoards, sent_before, sent_after);
  EXPECT_GT(sent_after, 0);
  EXPECT_LE(sent_before + sent_after, kOtaBoards * (image_bytes + 8192)) << "before " << sent_before << ", after " << sent_after;
  EXPECT_LT(sent_after, kOtaBoards * image_bytes - kOtaBoards * 8192.0) << "the downloads started over";
  // The events of both uwbd runs are in SQLite: every board's downloading (before the kill) and
  // succeeded (after it).
  const json ev = site.Events(id);
  int downloading = 0, succeeded = 0;
  for (const auto& e : ev["events"]) {
    downloading += e["state"] == "downloading";
    succeeded += e["state"] == "succeeded";
  }
  EXPECT_EQ(downloading, kOtaBoards) << ev.dump(1);
  EXPECT_EQ(succeeded, kOtaBoards) << ev.dump(1);
}

// Killed while anchors are rebooting into / on trial with the new image (K = 2 of them at a time,
// so the others are still ready or waiting): after the restart the boards on trial confirm to the
// new uwbd, the ones whose apply was lost are applied again, and the rollout completes.
TEST(OtaRolloutRestart, KillNineWithBoardsOnTrialResumesAndCompletes) {
  const TempDir temp("uwbd-ota-kill");
  OtaSite site(temp.path(), {{}, 16, 10});
  ASSERT_NO_FATAL_FAILURE(site.Start());
  const int64_t image = site.AddImage("v020", OtaPayload("uwb-rtls 0.2.0 ", 4096), "0.2.0");
  ASSERT_GT(image, 0);
  const int64_t id = site.CreateRollout(image, 0.0, {{"waves", "100%"}, {"max_anchors_down", 2}});
  ASSERT_GT(id, 0);

  ASSERT_TRUE(WaitFor([&] {
    const json r = site.Rollout(id);
    return site.CountBoards(r, "BOARD_ROLLOUT_STATE_TRIAL") + site.CountBoards(r, "BOARD_ROLLOUT_STATE_APPLYING") > 0 &&
           site.CountBoards(r, "BOARD_ROLLOUT_STATE_SUCCEEDED") < kOtaBoards - 2;
  }, 20000)) << site.Rollout(id).dump(1) << site.Logs();
  const json before = site.Rollout(id);
  ASSERT_NO_FATAL_FAILURE(site.RestartUwbd(SIGKILL));

  const bool done = WaitFor([&] { return site.Rollout(id)["state"] == "ROLLOUT_STATE_COMPLETED"; }, 40000);
  const json r = site.Rollout(id);
  ASSERT_TRUE(done) << "before the kill:\n" << before.dump(1) << "\nnow:\n" << r.dump(1) << site.Logs();
  ExpectAllSucceeded(site, r);
}

}  // namespace
}  // namespace uwb::testing
