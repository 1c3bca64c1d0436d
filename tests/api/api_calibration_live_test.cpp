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
#include <memory>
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

// Every board (5 anchors, 1 tag) acked the latest revision.
bool AllAcked(const UwbdSite& site) {
  const Reply r = site.Admin(http::verb::get, "/v1/config/status");
  if (!r.json.is_object() || !r.json.contains("boards") || r.json["boards"].size() != 6) return false;
  for (const auto& b : r.json["boards"])
    if (!b.value("up_to_date", false)) return false;
  return true;
}

bool WaitAllAcked(const UwbdSite& site, std::chrono::seconds limit) {
  const auto deadline = std::chrono::steady_clock::now() + limit;
  while (!AllAcked(site) && std::chrono::steady_clock::now() < deadline) std::this_thread::sleep_for(std::chrono::milliseconds(100));
  return AllAcked(site);
}

// The surveys (uncalibrated survey.csv, the boards' true delays in truth.csv), uwbd (enroll auto)
// and the uwbsim boards, every board configured.
void StartUncalibratedSite(UwbdSite& site, std::unique_ptr<ChildProcess>* sim) {
  {
    ChildProcess truth(UWBSIM_BINARY, {"--scenario", kScenario, "--write-survey", site.dir() + "/truth.csv", "--calibrated"});
    ASSERT_EQ(truth.WaitExit(std::chrono::seconds(30)), 0) << truth.output();
    ChildProcess survey(UWBSIM_BINARY, {"--scenario", kScenario, "--write-survey", site.dir() + "/survey.csv"});
    ASSERT_EQ(survey.WaitExit(std::chrono::seconds(30)), 0) << survey.output();
  }
  site.AddConfig("enroll = \"auto\"\nsurvey = \"" + site.dir() + "/survey.csv\"\n");
  ASSERT_NO_FATAL_FAILURE(site.Start());
  *sim = std::make_unique<ChildProcess>(
      UWBSIM_BINARY, std::vector<std::string>{"--scenario", kScenario, "--gateway", "127.0.0.1:" + std::to_string(site.udp_port()),
                                              "--gateway-key", site.state_dir() + "/gateway.pub", "--quiet"});
  ASSERT_TRUE(WaitAllAcked(site, std::chrono::seconds(60))) << "boards not enrolled and configured\n" << site.process().output();
}

// Polls GET /v1/calibration/runs/{id} until DONE or FAILED (at most `limit`).
Reply WaitFinished(const UwbdSite& site, uint32_t run_id, std::chrono::seconds limit) {
  const auto t0 = std::chrono::steady_clock::now();
  Reply run;
  for (;;) {
    run = site.Admin(http::verb::get, "/v1/calibration/runs/" + std::to_string(run_id));
    const std::string state = run.json.is_object() ? run.json.value("state", "") : "";
    if (run.status != 200u || state == "CALIBRATION_STATE_DONE" || state == "CALIBRATION_STATE_FAILED") return run;
    if (std::chrono::steady_clock::now() - t0 > limit) return run;
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
}

TEST(CalibrationLive, UncalibratedSiteRunAcceptAndEveryBoardAcks) {
  UwbdSite site;
  std::unique_ptr<ChildProcess> sim_process;
  ASSERT_NO_FATAL_FAILURE(StartUncalibratedSite(site, &sim_process));
  ChildProcess& sim = *sim_process;
  const auto true_delays = SurveyDelays(site.dir() + "/truth.csv");
  ASSERT_EQ(true_delays.size(), 5u);
  auto all_acked = [&] { return AllAcked(site); };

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


// Runs are kept across a uwbd restart (docs/calibration.md "Runs kept across restarts"): a DONE
// run, uwbd stopped (SIGTERM) and started again on the same state directory, the run served again
// by id and in the list, accepted after the restart; every board (reconnected to the new uwbd
// process) acks the accepted revision; `uwbctl calibrate list` / `show` print it.
TEST(CalibrationLive, ADoneRunSurvivesARestartAndIsAcceptedAfterIt) {
  UwbdSite site;
  std::unique_ptr<ChildProcess> sim;
  ASSERT_NO_FATAL_FAILURE(StartUncalibratedSite(site, &sim));
  const auto t0 = std::chrono::steady_clock::now();
  Reply start = site.Admin(http::verb::post, "/v1/calibration/runs", R"({"rounds":5,"delays":true})");
  ASSERT_EQ(start.status, 200u) << start.body;
  const uint32_t run_id = start.json.value("run_id", 0u);
  const Reply before = WaitFinished(site, run_id, std::chrono::seconds(30));
  ASSERT_EQ(before.json.value("state", ""), "CALIBRATION_STATE_DONE") << before.body;
  ASSERT_EQ(before.json["anchors"].size(), 5u);

  ASSERT_EQ(site.Stop(SIGTERM), 0) << site.process().output();
  ASSERT_NO_FATAL_FAILURE(site.Start());
  const Reply after = site.Admin(http::verb::get, "/v1/calibration/runs/" + std::to_string(run_id));
  ASSERT_EQ(after.status, 200u) << after.body;
  EXPECT_EQ(after.json.value("state", ""), "CALIBRATION_STATE_DONE") << after.body;
  EXPECT_EQ(after.json.value("who", ""), before.json.value("who", "?"));
  ASSERT_EQ(after.json["anchors"].size(), 5u);
  for (size_t i = 0; i < 5; ++i) {
    EXPECT_EQ(after.json["anchors"][i].value("proposed_delay_ticks", 0u), before.json["anchors"][i].value("proposed_delay_ticks", 1u));
    EXPECT_EQ(after.json["anchors"][i].value("acceptable", false), before.json["anchors"][i].value("acceptable", true));
  }
  const Reply list = site.Admin(http::verb::get, "/v1/calibration/runs");
  ASSERT_EQ(list.status, 200u) << list.body;
  ASSERT_GE(list.json["runs"].size(), 1u) << list.body;
  EXPECT_EQ(list.json["runs"][0].value("run_id", 0u), run_id) << list.body;
  EXPECT_EQ(site.Admin(http::verb::get, "/v1/calibration/runs?limit=51").status, 400u);
  const Reply unknown = site.Admin(http::verb::get, "/v1/calibration/runs/12345");
  EXPECT_EQ(unknown.status, 404u) << unknown.body;
  EXPECT_NE(unknown.body.find("calibration run 12345"), std::string::npos) << unknown.body;
  // The boards reconnect to the new process; then the accept after the restart.
  ASSERT_TRUE(WaitAllAcked(site, std::chrono::seconds(20))) << "boards did not reconnect after the restart";
  Reply acc = site.Admin(http::verb::post, "/v1/calibration/runs/" + std::to_string(run_id) + "/accept", "{}");
  ASSERT_EQ(acc.status, 200u) << acc.body;
  EXPECT_EQ(acc.json["accepted"].size(), 5u) << acc.body;
  EXPECT_TRUE(WaitAllAcked(site, std::chrono::seconds(20))) << "boards did not ack the revision accepted after the restart";
  const Reply status = site.Admin(http::verb::get, "/v1/config/status");
  EXPECT_EQ(std::stoll(status.json.value("latest_revision", std::string("0"))),
            std::stoll(acc.json.value("config_revision", std::string("0"))));
  for (const auto& a : site.Admin(http::verb::get, "/v1/anchors").json["anchors"]) {
    for (const auto& r : after.json["anchors"]) {
      if (r.value("anchor_id", "") == a.value("id", "")) {
        EXPECT_EQ(a.value("antenna_delay_ticks", 0u), r.value("proposed_delay_ticks", 1u));
      }
    }
  }
  const std::string server = "127.0.0.1:" + std::to_string(site.grpc_port());
  ChildProcess ls(UWBCTL_BINARY, {"calibrate", "list", "--server", server, "--state-dir", site.state_dir()});
  ASSERT_EQ(ls.WaitExit(std::chrono::seconds(20)), 0) << ls.output();
  EXPECT_NE(ls.output().find(std::to_string(run_id)), std::string::npos) << ls.output();
  ChildProcess show(UWBCTL_BINARY, {"calibrate", "show", std::to_string(run_id), "--server", server, "--state-dir", site.state_dir()});
  ASSERT_EQ(show.WaitExit(std::chrono::seconds(20)), 0) << show.output();
  EXPECT_NE(show.output().find("accepted in revision"), std::string::npos) << show.output();
  std::printf("calibration across a restart: %.1f s wall in all\n%s%s",
              std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), ls.output().c_str(),
              show.output().c_str());
  sim->Stop(SIGINT);
  EXPECT_EQ(site.Stop(), 0) << site.process().output();
}

}  // namespace
}  // namespace uwb::testing
