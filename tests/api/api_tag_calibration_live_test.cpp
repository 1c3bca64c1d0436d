// Tag calibration at a surveyed point through REST against real processes (issue 13): uwbd
// (--enroll auto, the survey from `uwbsim --write-survey`: the anchors' delays are their true ones,
// 16385) and uwbsim in real time over loopback UDP, its one static tag uncalibrated with a true
// delay offset of +120 ticks (tests/api/paper-room-tag-delay.toml). The tag's position error is
// measured from /v1/positions/latest; POST /v1/calibration/tags says "the tag is at (3, 4, 1)",
// GET it until DONE (the proposal within 3 ticks of the truth, not flagged), POST .../accept, the
// tag acks the BoardSettings, and its position error drops (server estimate 0.59 -> 0.03 m,
// onboard 0.56 -> 0.10 m). A wrong point is flagged and refused without force; `uwbctl calibrate
// tag` runs once more; GET /v1/calibration/tags and `uwbctl calibrate tag --list` list all three
// kept calibrations newest first. About 27 s.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <thread>

#include "tests/api/api_test_util.h"

namespace uwb::testing {
namespace {

const std::string kScenario = std::string(UWB_TEST_DIR) + "/paper-room-tag-delay.toml";
constexpr const char* kTag = "0xdeca000000000001";
constexpr double kX = 3.0, kY = 4.0, kZ = 1.0;

// Mean horizontal+vertical error of the tag's latest server and onboard estimates over `seconds`.
struct Errors {
  double server_m = 0, tag_m = 0;
  int server_n = 0, tag_n = 0;
};
Errors MeasureErrors(const UwbdSite& site, double seconds) {
  Errors e;
  const auto end = std::chrono::steady_clock::now() + std::chrono::milliseconds(int64_t(seconds * 1000));
  while (std::chrono::steady_clock::now() < end) {
    const Reply r = site.Admin(http::verb::get, "/v1/positions/latest");
    if (r.json.is_object() && r.json.contains("positions")) {
      for (const auto& p : r.json["positions"]) {
        if (p.value("tag_id", "") != kTag || !p.contains("position")) continue;
        const auto& q = p["position"];
        const double err = std::hypot(q.value("x_m", 0.0) - kX, q.value("y_m", 0.0) - kY, q.value("z_m", 0.0) - kZ);
        if (p.value("source", "") == "POSITION_SOURCE_SERVER") {
          e.server_m += err;
          ++e.server_n;
        } else {
          e.tag_m += err;
          ++e.tag_n;
        }
      }
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
  }
  if (e.server_n) e.server_m /= e.server_n;
  if (e.tag_n) e.tag_m /= e.tag_n;
  return e;
}

Reply WaitDone(const UwbdSite& site, uint32_t id) {
  Reply r;
  const auto t0 = std::chrono::steady_clock::now();
  for (;;) {
    r = site.Admin(http::verb::get, "/v1/calibration/tags/" + std::to_string(id));
    const std::string state = r.json.is_object() ? r.json.value("state", "") : "";
    if (r.status != 200 || state == "TAG_CALIBRATION_STATE_DONE" || state == "TAG_CALIBRATION_STATE_FAILED") return r;
    if (std::chrono::steady_clock::now() - t0 > std::chrono::seconds(30)) return r;
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
}

TEST(TagCalibrationLive, UncalibratedTagAtAKnownPointAcceptAckAndItsErrorDrops) {
  UwbdSite site;
  {
    ChildProcess survey(UWBSIM_BINARY, {"--scenario", kScenario, "--write-survey", site.dir() + "/survey.csv"});
    ASSERT_EQ(survey.WaitExit(std::chrono::seconds(30)), 0) << survey.output();
  }
  site.AddConfig("enroll = \"auto\"\nsurvey = \"" + site.dir() + "/survey.csv\"\n");
  site.Start();
  ChildProcess sim(UWBSIM_BINARY, {"--scenario", kScenario, "--gateway", "127.0.0.1:" + std::to_string(site.udp_port()),
                                   "--gateway-key", site.state_dir() + "/gateway.pub", "--quiet"});
  auto all_acked = [&] {
    const Reply r = site.Admin(http::verb::get, "/v1/config/status");
    if (!r.json.is_object() || !r.json.contains("boards") || r.json["boards"].size() != 6) return false;
    for (const auto& b : r.json["boards"])
      if (!b.value("up_to_date", false)) return false;
    return true;
  };
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(30);
  while (!all_acked() && std::chrono::steady_clock::now() < deadline) std::this_thread::sleep_for(std::chrono::milliseconds(200));
  ASSERT_TRUE(all_acked()) << "boards not enrolled and configured\n" << site.process().output();
  std::this_thread::sleep_for(std::chrono::seconds(2));  // the trackers settle
  const Errors before = MeasureErrors(site, 2.0);
  ASSERT_GT(before.server_n + before.tag_n, 0) << "no positions of the tag";

  // Refusals name what is wrong.
  Reply bad = site.Admin(http::verb::post, "/v1/calibration/tags", R"({"device_id":"0xdeca000000000002","x_m":1})");
  EXPECT_EQ(bad.status, 400u) << bad.body;  // an anchor
  EXPECT_NE(bad.body.find("not a tag"), std::string::npos) << bad.body;

  // A point 0.6 m off: flagged, and not accepted without force.
  Reply wrong = site.Admin(http::verb::post, "/v1/calibration/tags",
                           std::string(R"({"device_id":")") + kTag + R"(","x_m":3.6,"y_m":4.0,"z_m":1.0,"duration_s":3})");
  ASSERT_EQ(wrong.status, 200u) << wrong.body;
  Reply w = WaitDone(site, wrong.json.value("calibration_id", 0u));
  ASSERT_EQ(w.json.value("state", ""), "TAG_CALIBRATION_STATE_DONE") << w.body;
  EXPECT_TRUE(w.json.value("inconsistent", false)) << w.body;
  Reply wacc = site.Admin(http::verb::post,
                          "/v1/calibration/tags/" + std::to_string(w.json.value("calibration_id", 0u)) + "/accept", "{}");
  EXPECT_EQ(wacc.status, 412u) << wacc.body;
  EXPECT_NE(wacc.body.find("tag moved or wrong point"), std::string::npos) << wacc.body;

  // The right point.
  const auto t0 = std::chrono::steady_clock::now();
  Reply start = site.Admin(http::verb::post, "/v1/calibration/tags",
                           std::string(R"({"device_id":")") + kTag + R"(","x_m":3.0,"y_m":4.0,"z_m":1.0,"duration_s":5})");
  ASSERT_EQ(start.status, 200u) << start.body;
  const uint32_t id = start.json.value("calibration_id", 0u);
  ASSERT_NE(id, 0u) << start.body;
  EXPECT_EQ(start.json.value("state", ""), "TAG_CALIBRATION_STATE_COLLECTING") << start.body;
  Reply done = WaitDone(site, id);
  ASSERT_EQ(done.json.value("state", ""), "TAG_CALIBRATION_STATE_DONE") << done.body;
  const int proposed = int(done.json.value("proposed_delay_ticks", 0u));
  const double sigma = done.json.value("delay_sigma_ticks", 0.0);
  std::printf("tag calibration: %.1f s wall, %u ranges from %u anchors, delay error %.2f +- %.2f ticks, register 16385 -> %d "
              "(true TX 16440, RX 16450: ideal 16445), chi2 %.1f (limit %.1f)\n",
              std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), done.json.value("ranges", 0u),
              done.json.value("anchors_heard", 0u), done.json.value("delay_error_ticks", 0.0), sigma, proposed,
              done.json.value("chi2", 0.0), done.json.value("chi2_limit", 0.0));
  EXPECT_FALSE(done.json.value("inconsistent", true)) << done.body;
  EXPECT_EQ(done.json["anchors"].size(), 5u) << done.body;
  EXPECT_NEAR(proposed, 16445, 3) << done.body;
  EXPECT_GT(sigma, 0);
  EXPECT_LT(sigma, 3.0);
  // Nothing changed on the tag before the accept.
  EXPECT_EQ(site.Admin(http::verb::get, std::string("/v1/devices/") + kTag).json.value("antenna_delay_ticks", 1u), 0u);

  Reply acc = site.Admin(http::verb::post, "/v1/calibration/tags/" + std::to_string(id) + "/accept", "{}");
  ASSERT_EQ(acc.status, 200u) << acc.body;
  EXPECT_TRUE(acc.json.value("accepted", false)) << acc.body;
  const auto t1 = std::chrono::steady_clock::now();
  Reply after_acc;
  for (;;) {
    after_acc = site.Admin(http::verb::get, "/v1/calibration/tags/" + std::to_string(id));
    if (after_acc.json.value("acked", false) || std::chrono::steady_clock::now() - t1 > std::chrono::seconds(10)) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  ASSERT_TRUE(after_acc.json.value("acked", false)) << "the tag did not ack its BoardSettings\n" << after_acc.body;
  EXPECT_EQ(site.Admin(http::verb::get, std::string("/v1/devices/") + kTag).json.value("antenna_delay_ticks", 0u),
            unsigned(proposed));

  std::this_thread::sleep_for(std::chrono::seconds(8));  // the trackers move to the corrected ranges (the onboard
                                                        // one holds a still tag: it moves slowly)
  const Errors after = MeasureErrors(site, 2.0);
  std::printf("tag position error (mean of /v1/positions/latest over 2 s): server %.3f -> %.3f m, onboard %.3f -> %.3f m\n",
              before.server_m, after.server_m, before.tag_m, after.tag_m);
  // The server's estimate uses each epoch's ranges: it lands on the calibrated accuracy (about
  // 3 cm here) at once. The tag's onboard tracker holds a still tag and walks to the corrected
  // position slowly (about 10 cm left after 8 s): asserted to have more than halved.
  ASSERT_GT(before.server_n, 0);
  ASSERT_GT(after.server_n, 0);
  EXPECT_LT(after.server_m, 0.2 * before.server_m);
  EXPECT_LT(after.server_m, 0.06);
  if (before.tag_n > 0 && after.tag_n > 0) {
    EXPECT_LT(after.tag_m, 0.5 * before.tag_m);
  }

  // The same from a terminal: `uwbctl calibrate tag` now finds the tag calibrated (nothing to change).
  ChildProcess ctl(UWBCTL_BINARY, {"calibrate", "tag", "--server", "127.0.0.1:" + std::to_string(site.grpc_port()),
                                   "--state-dir", site.state_dir(), "--tag", kTag, "--at", "3,4,1", "--duration", "2"});
  ASSERT_EQ(ctl.WaitExit(std::chrono::seconds(30)), 0) << ctl.output();
  std::printf("%s", ctl.output().c_str());
  EXPECT_NE(ctl.output().find("collecting"), std::string::npos) << ctl.output();  // progress lines
  EXPECT_NE(ctl.output().find("RESID_CM"), std::string::npos) << ctl.output();
  EXPECT_NE(ctl.output().find("delay " + std::to_string(proposed) + " -> "), std::string::npos) << ctl.output();

  // Every calibration is kept (store table tag_calibrations): listed newest first, and an older one
  // read by id with its result and acceptance.
  const uint32_t wrong_id = w.json.value("calibration_id", 0u);
  Reply list = site.Admin(http::verb::get, "/v1/calibration/tags");
  ASSERT_EQ(list.status, 200u) << list.body;
  ASSERT_TRUE(list.json.contains("calibrations")) << list.body;
  ASSERT_EQ(list.json["calibrations"].size(), 3u) << list.body;
  EXPECT_EQ(list.json["calibrations"][1].value("calibration_id", 0u), id) << list.body;
  EXPECT_EQ(list.json["calibrations"][2].value("calibration_id", 0u), wrong_id) << list.body;
  EXPECT_TRUE(list.json["calibrations"][1].value("accepted", false)) << list.body;
  EXPECT_GT(list.json["calibrations"][0].value("started_at_ms", std::string("0")),
            list.json["calibrations"][2].value("started_at_ms", std::string("0"))) << list.body;
  Reply old = site.Admin(http::verb::get, "/v1/calibration/tags/" + std::to_string(id));
  ASSERT_EQ(old.status, 200u) << old.body;
  EXPECT_EQ(int(old.json.value("proposed_delay_ticks", 0u)), proposed) << old.body;
  EXPECT_TRUE(old.json.value("acked", false)) << old.body;
  ChildProcess ls(UWBCTL_BINARY, {"calibrate", "tag", "--list", "--server", "127.0.0.1:" + std::to_string(site.grpc_port()),
                                  "--state-dir", site.state_dir()});
  ASSERT_EQ(ls.WaitExit(std::chrono::seconds(30)), 0) << ls.output();
  std::printf("%s", ls.output().c_str());
  EXPECT_NE(ls.output().find(std::to_string(wrong_id)), std::string::npos) << ls.output();
  EXPECT_NE(ls.output().find("acked"), std::string::npos) << ls.output();
  sim.Stop(SIGINT);
  EXPECT_EQ(site.Stop(), 0) << site.process().output();
}

}  // namespace
}  // namespace uwb::testing
