// A firmware rollout end to end over real processes (issue 14): a real `uwbd` (auto enrolment, the
// scenario's survey, a release key it trusts), a real `uwbsim` site (five anchors and a tag) whose
// boards trust the same key, images made by the real `uwbctl firmware keygen` / `sign`, uploaded as
// a streamed POST /v1/firmware, and a rollout made with POST /v1/rollouts. The boards download over
// their sessions, verify, reboot on OTA_APPLY into the trial image, pass (or fail) their health
// check and report; the test reads the outcome back from GET /v1/rollouts/{id} and /v1/devices.
// Bounded: each case waits at most 45 s for its rollout; measured 1.4 s and 3.8 s on 2 cores
// (uwbsim health check 3 s, 4 KiB payloads).
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cstdio>
#include <cstdlib>
#include <map>
#include <vector>
#include <algorithm>
#include <string>

#include "tests/gateway/ota_site.h"

namespace uwb::testing {
namespace {

using nlohmann::json;
constexpr int kBoards = kOtaBoards;

// Every board downloads, reboots into 0.2.0, passes its health check; the rollout completes and
// the tag goes on producing positions.
TEST(OtaRolloutE2e, EveryBoardUpdatesAndTheSiteKeepsPositioning) {
  const TempDir temp("uwbd-ota-e2e");
  OtaSite site(temp.path());
  ASSERT_NO_FATAL_FAILURE(site.WithMqtt());
  ASSERT_NO_FATAL_FAILURE(site.Start());
  const int64_t image = site.AddImage("v020", OtaPayload("uwb-rtls 0.2.0 ", 4096), "0.2.0");
  ASSERT_GT(image, 0);
  const int64_t id = site.CreateRollout(image, 0.0);
  ASSERT_GT(id, 0);

  const bool done = WaitFor([&] { return site.Rollout(id)["state"] == "ROLLOUT_STATE_COMPLETED"; }, 45000);
  const json r = site.Rollout(id);
  ASSERT_TRUE(done) << r.dump(1) << site.Logs();
  if (std::getenv("OTA_E2E_DUMP")) std::fprintf(stderr, "%s\n%s\n", r.dump(1).c_str(), site.Logs().c_str());
  ASSERT_EQ(r["boards"].size(), size_t(kBoards)) << r.dump(1);
  for (const auto& b : r["boards"]) {
    EXPECT_EQ(b["state"], "BOARD_ROLLOUT_STATE_SUCCEEDED") << b.dump();
    EXPECT_EQ(b["from_version"], "0.1.0") << b.dump();
  }
  // The devices' versions come from their Hellos after the reboot (recorded with the last-seen batch).
  EXPECT_TRUE(WaitFor([&] {
    const json j = site.Devices();
    if (!j.is_object() || j["devices"].size() != size_t(kBoards)) return false;
    for (const auto& dv : j["devices"]) {
      if (dv["firmware_version"] != "0.2.0") return false;
    }
    return true;
  }, 5000)) << site.Devices().dump(1);
  // Each board's last OtaStatus (Device.ota, in memory): APPLIED 0.2.0 (a board that applied holds
  // no download any more: bytes_received 0), with the image's size from the repository.
  const json devices = site.Devices();
  ASSERT_EQ(devices["devices"].size(), size_t(kBoards)) << devices.dump(1);
  for (const auto& dv : devices["devices"]) {
    ASSERT_TRUE(dv.contains("ota")) << dv.dump(1);
    const json& o = dv["ota"];
    EXPECT_EQ(o["state"], "DEVICE_OTA_STATE_APPLIED") << dv.dump(1);
    EXPECT_EQ(Int(o["image_id"]), image) << dv.dump(1);
    EXPECT_EQ(o["image_version"], "0.2.0") << dv.dump(1);
    EXPECT_EQ(o["running_version"], "0.2.0") << dv.dump(1);
    EXPECT_EQ(o["error"], "") << dv.dump(1);
    EXPECT_GT(Int(o["image_size_bytes"]), 4096) << dv.dump(1);  // header + payload
    EXPECT_EQ(Int(o["bytes_received"]), 0) << dv.dump(1);
    EXPECT_GT(Int(o["updated_ms"]), 0) << dv.dump(1);
  }
  // uwbctl shows the version and the OTA state of each board.
  std::string listed;
  ASSERT_EQ(RunUwbctl("devices list " + site.UwbctlServer(), &listed), 0) << listed;
  EXPECT_NE(listed.find("OTA"), std::string::npos) << listed;
  size_t applied = 0;
  for (size_t at = listed.find("applied"); at != std::string::npos; at = listed.find("applied", at + 1)) ++applied;
  EXPECT_EQ(applied, size_t(kBoards)) << listed;
  // MQTT: every board's status went through each OTA state in order (each state change is
  // published), ending applied on 0.2.0.
  std::map<std::string, std::vector<std::string>> states;  // per topic, consecutive duplicates merged
  const bool all_applied = WaitFor([&] {
    states.clear();
    for (const auto& [topic, j] : site.StatusMessages()) {
      if (!j.contains("ota")) continue;
      auto& v = states[topic];
      const std::string st = j["ota"]["state"];
      if (v.empty() || v.back() != st) v.push_back(st);
    }
    if (states.size() != size_t(kBoards)) return false;
    for (const auto& [topic, v] : states) {
      if (v.back() != "applied") return false;
    }
    return true;
  }, 10000);
  std::string seen;
  for (const auto& [topic, v] : states) {
    seen += topic + ":";
    for (const auto& st : v) seen += " " + st;
    seen += "\n";
  }
  ASSERT_TRUE(all_applied) << seen << site.MqttLogs();
  const std::vector<std::string> expected{"downloading", "verifying", "ready", "trial", "applied"};
  for (const auto& [topic, v] : states) {
    // The first status may come from a snapshot taken after the download started: a suffix.
    ASSERT_LE(v.size(), expected.size()) << seen;
    EXPECT_TRUE(std::equal(v.begin(), v.end(), expected.end() - std::ptrdiff_t(v.size()))) << seen;
    EXPECT_GE(v.size(), 4u) << seen << site.MqttLogs();  // at least verifying, ready, trial, applied
  }
  // The rollout is durable: a restarted uwbd has it as it was.
  ASSERT_NO_FATAL_FAILURE(site.RestartUwbd());
  const json again = site.Rollout(id);
  EXPECT_EQ(again["state"], "ROLLOUT_STATE_COMPLETED") << again.dump(1);
  EXPECT_EQ(again["boards"], r["boards"]);
  // Positions go on after the rollout (and the restart).
  const int64_t after = LatestPositionNs(site.http_port(), site.token());
  EXPECT_TRUE(WaitFor([&] { return LatestPositionNs(site.http_port(), site.token()) > after; }, 5000))
      << GetJson(site.http_port(), "/v1/positions/latest", site.token()).dump();
}

// One image whose radio does not come up (uwbsim's UWBSIM:NO-RADIO convention): the first wave's
// board fails its health check and rolls back; with max_failure_ratio 0 the rollout halts itself
// and no other board is touched.
TEST(OtaRolloutE2e, AFailedHealthCheckRollsBackAndHaltsTheRollout) {
  const TempDir temp("uwbd-ota-e2e");
  OtaSite site(temp.path());
  ASSERT_NO_FATAL_FAILURE(site.Start());
  const int64_t image = site.AddImage("bad", OtaPayload("UWBSIM:NO-RADIO ", 4096), "0.3.0");
  ASSERT_GT(image, 0);
  const int64_t id = site.CreateRollout(image, 0.0);
  ASSERT_GT(id, 0);

  const bool halted = WaitFor([&] { return site.Rollout(id)["state"] == "ROLLOUT_STATE_HALTED"; }, 45000);
  const json r = site.Rollout(id);
  ASSERT_TRUE(halted) << r.dump(1) << site.Logs();
  int rolled_back = 0, untouched = 0;
  for (const auto& b : r["boards"]) {
    if (b["state"] == "BOARD_ROLLOUT_STATE_ROLLED_BACK") {
      ++rolled_back;
      EXPECT_NE(b["reason"].get<std::string>().find("health"), std::string::npos) << b.dump();
    }
    if (b["state"] == "BOARD_ROLLOUT_STATE_QUEUED") ++untouched;
  }
  EXPECT_EQ(rolled_back, 1) << r.dump(1);
  EXPECT_EQ(untouched, kBoards - 1) << r.dump(1);
  EXPECT_NE(r["reason"].get<std::string>().find("maximum failure ratio"), std::string::npos) << r.dump(1);
  // The rolled-back board's OTA status names the reason; the untouched ones sent none.
  const json devices = site.Devices();
  int ota_rolled_back = 0, without_ota = 0;
  for (const auto& dv : devices["devices"]) {
    if (!dv.contains("ota")) {
      ++without_ota;
      continue;
    }
    if (dv["ota"]["state"] == "DEVICE_OTA_STATE_ROLLED_BACK") {
      ++ota_rolled_back;
      EXPECT_EQ(dv["ota"]["error"], "HEALTH_CHECK") << dv.dump(1);
      EXPECT_EQ(dv["ota"]["running_version"], "0.1.0") << dv.dump(1);
    }
  }
  EXPECT_EQ(ota_rolled_back, 1) << devices.dump(1);
  EXPECT_EQ(without_ota, kBoards - 1) << devices.dump(1);
  // The rolled-back board is back on the factory image.
  EXPECT_TRUE(WaitFor([&] {
    const json j = site.Devices();
    if (!j.is_object()) return false;
    for (const auto& dv : j["devices"]) {
      if (dv["firmware_version"] != "0.1.0") return false;
    }
    return true;
  }, 5000)) << site.Devices().dump(1);
}

}  // namespace
}  // namespace uwb::testing
