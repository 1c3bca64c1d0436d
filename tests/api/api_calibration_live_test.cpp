// Calibration through REST against real processes (issue 13): uwbd (--enroll auto, the survey from
// `uwbsim --write-survey` WITHOUT --calibrated: every anchor at the nominal 16385 ticks) and uwbsim
// boards (uncalibrated: their true delays spread around the nominal) in real time over loopback
// UDP. POST /v1/calibration/runs, GET it until DONE, check the proposed delays against the boards'
// true ones (a second `--write-survey --calibrated` file says them), POST .../accept, and every
// board acks the new revision; the survey holds the accepted delays. Tag accuracy is asserted in
// tests/sim/sim_calibration_test (it needs the simulator's truth).
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <fstream>
#include <map>
#include <sstream>
#include <thread>

#include "tests/api/api_test_util.h"

namespace uwb::testing {
namespace {

const std::string kScenario = std::string(UWB_SCENARIO_DIR) + "/paper-room.toml";

// survey.csv: id,x,y,z,antenna_delay,device -> id -> antenna_delay.
std::map<std::string, int> SurveyDelays(const std::string& path) {
  std::map<std::string, int> out;
  std::ifstream in(path);
  std::string line;
  std::getline(in, line);
  while (std::getline(in, line)) {
    std::stringstream ss(line);
    std::string f[6];
    for (auto& x : f) std::getline(ss, x, ',');
    if (!f[0].empty()) out[f[0]] = std::stoi(f[4]);
  }
  return out;
}

TEST(CalibrationLive, UncalibratedSiteRunAcceptAndEveryBoardAcks) {
  UwbdSite site;
  {
    ChildProcess truth(UWBSIM_BINARY, {"--scenario", kScenario, "--write-survey", site.dir() + "/truth.csv", "--calibrated"});
    ASSERT_EQ(truth.WaitExit(std::chrono::seconds(30)), 0) << truth.output();
    ChildProcess survey(UWBSIM_BINARY, {"--scenario", kScenario, "--write-survey", site.dir() + "/survey.csv"});
    ASSERT_EQ(survey.WaitExit(std::chrono::seconds(30)), 0) << survey.output();
  }
  const auto true_delays = SurveyDelays(site.dir() + "/truth.csv");
  ASSERT_EQ(true_delays.size(), 5u);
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
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  while (!all_acked() && std::chrono::steady_clock::now() < deadline) std::this_thread::sleep_for(std::chrono::milliseconds(200));
  ASSERT_TRUE(all_acked()) << "boards not enrolled and configured\n" << site.process().output();

  // A bad request is refused naming the anchor.
  Reply bad = site.Admin(http::verb::post, "/v1/calibration/runs", R"({"anchors":["no-such-anchor"]})");
  EXPECT_EQ(bad.status, 400u) << bad.body;
  EXPECT_NE(bad.body.find("no-such-anchor"), std::string::npos) << bad.body;

  const auto t0 = std::chrono::steady_clock::now();
  Reply start = site.Admin(http::verb::post, "/v1/calibration/runs", R"({"rounds":10,"delays":true})");
  ASSERT_EQ(start.status, 200u) << start.body;
  const uint32_t run_id = start.json.value("run_id", 0u);
  ASSERT_NE(run_id, 0u) << start.body;
  // A second run while this one goes is refused.
  EXPECT_EQ(site.Admin(http::verb::post, "/v1/calibration/runs", "{}").status, 412u);  // FAILED_PRECONDITION
  Reply run;
  for (;;) {
    run = site.Admin(http::verb::get, "/v1/calibration/runs/" + std::to_string(run_id));
    ASSERT_EQ(run.status, 200u) << run.body;
    const std::string state = run.json.value("state", "");
    if (state == "CALIBRATION_STATE_DONE" || state == "CALIBRATION_STATE_FAILED") break;
    ASSERT_LT(std::chrono::steady_clock::now() - t0, std::chrono::seconds(60)) << run.body;
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  const double wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  ASSERT_EQ(run.json.value("state", ""), "CALIBRATION_STATE_DONE") << run.body;
  EXPECT_EQ(run.json.value("pairs_heard", 0u), 10u) << run.body;
  std::printf("calibration over REST: %.2f s wall (real-time site), ranging %.2f s\n", wall_s,
              run.json.value("ranging_s", 0.0));
  EXPECT_LE(wall_s, 20.0);
  ASSERT_EQ(run.json["anchors"].size(), 5u) << run.body;
  double sq = 0, sq0 = 0;
  for (const auto& a : run.json["anchors"]) {
    const std::string id = a.value("anchor_id", "");
    ASSERT_TRUE(true_delays.count(id)) << id;
    EXPECT_TRUE(a.value("acceptable", false)) << a.dump();
    const double err = double(a.value("proposed_delay_ticks", 0u)) - true_delays.at(id);
    const double err0 = 16385.0 - true_delays.at(id);
    sq += err * err;
    sq0 += err0 * err0;
  }
  std::printf("register error rms vs the boards' true delay (mean of TX, RX): %.2f -> %.2f ticks\n", std::sqrt(sq0 / 5),
              std::sqrt(sq / 5));
  EXPECT_LE(std::sqrt(sq / 5), 2.0);
  // Nothing changed before the accept.
  for (const auto& a : site.Admin(http::verb::get, "/v1/anchors").json["anchors"])
    EXPECT_EQ(a.value("antenna_delay_ticks", 0u), 16385u) << a.dump();

  Reply acc = site.Admin(http::verb::post, "/v1/calibration/runs/" + std::to_string(run_id) + "/accept", "{}");
  ASSERT_EQ(acc.status, 200u) << acc.body;
  EXPECT_EQ(acc.json["accepted"].size(), 5u) << acc.body;
  const auto t1 = std::chrono::steady_clock::now();
  while (!all_acked() && std::chrono::steady_clock::now() - t1 < std::chrono::seconds(20))
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  EXPECT_TRUE(all_acked()) << "boards did not ack the accepted revision";
  const Reply status = site.Admin(http::verb::get, "/v1/config/status");
  EXPECT_EQ(std::stoll(status.json.value("latest_revision", std::string("0"))), std::stoll(acc.json.value("config_revision", std::string("0"))));
  for (const auto& a : site.Admin(http::verb::get, "/v1/anchors").json["anchors"]) {
    for (const auto& r : run.json["anchors"]) {
      if (r.value("anchor_id", "") == a.value("id", "")) {
        EXPECT_EQ(a.value("antenna_delay_ticks", 0u), r.value("proposed_delay_ticks", 1u));
      }
    }
  }

  // The same from a terminal: `uwbctl calibrate --accept` starts a second run, waits, prints the
  // table and accepts; the boards ack that revision too.
  ChildProcess ctl(UWBCTL_BINARY, {"calibrate", "--server", "127.0.0.1:" + std::to_string(site.grpc_port()), "--state-dir",
                                   site.state_dir(), "--rounds", "5", "--accept", "--quiet"});
  ASSERT_EQ(ctl.WaitExit(std::chrono::seconds(60)), 0) << ctl.output();
  std::printf("%s", ctl.output().c_str());
  EXPECT_NE(ctl.output().find("ANCHOR"), std::string::npos) << ctl.output();
  EXPECT_NE(ctl.output().find("accepted"), std::string::npos) << ctl.output();
  const auto t2 = std::chrono::steady_clock::now();
  while (!all_acked() && std::chrono::steady_clock::now() - t2 < std::chrono::seconds(20))
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  EXPECT_TRUE(all_acked()) << "boards did not ack the revision uwbctl accepted";
  sim.Stop(SIGINT);
  EXPECT_EQ(site.Stop(), 0) << site.process().output();
}

}  // namespace
}  // namespace uwb::testing
