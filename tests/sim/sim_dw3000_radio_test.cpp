// uwbsim with SiteRadio::kDw3000 (every board runs the DW3000 driver over the register-level model)
// against the direct SimRadio: paper-room and paper-grid give the same accuracy within noise, the
// driver really carried the traffic, and nothing was malformed on the SPI side.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <string>

#include "firmware/sim/dw3000_model/dw3000_sim_board.h"
#include "firmware/sim/uwbsim/offline_run.h"
#include "firmware/sim/uwbsim/sim_site.h"
#include "tests/sim/sim_test_util.h"

namespace uwb {
namespace {

const std::string kScenarioDir = UWB_SCENARIO_DIR;

sim::OfflineSummary Run(const std::string& scenario, sim::SiteRadio radio, double seconds) {
  const sim::Scenario sc = testing::ScenarioFromFile(kScenarioDir + "/" + scenario);
  sim::OfflineOptions o;
  o.duration_s = seconds;
  o.site.calibrated_antenna_delays = true;
  o.site.radio = radio;
  sim::OfflineSummary s;
  std::string error;
  EXPECT_TRUE(sim::RunOffline(sc, o, &s, &error)) << error;
  return s;
}

void ExpectSameAccuracy(const std::string& scenario, double seconds) {
  const sim::OfflineSummary a = Run(scenario, sim::SiteRadio::kSim, seconds);
  const sim::OfflineSummary b = Run(scenario, sim::SiteRadio::kDw3000, seconds);
  EXPECT_GT(b.rounds, 0u);
  EXPECT_EQ(b.lost_rounds, a.lost_rounds);
  EXPECT_NEAR(b.updates_per_s_total, a.updates_per_s_total, 0.1);
  EXPECT_NEAR(b.range_error_m_mean, a.range_error_m_mean, 0.002);
  EXPECT_NEAR(b.range_error_m_std, a.range_error_m_std, 0.1 * a.range_error_m_std);
  EXPECT_EQ(b.collisions, a.collisions);
}

TEST(SimDw3000Radio, PaperRoomSameAccuracyAsSimRadio) {
  ExpectSameAccuracy("paper-room.toml", 20);
}
TEST(SimDw3000Radio, PaperGridSameAccuracyAsSimRadio) {
  ExpectSameAccuracy("paper-grid.toml", 30);
}

// The end-to-end static check of sim_end_to_end_test, through the driver: EKF within 10 cm.
TEST(SimDw3000Radio, PaperRoomStaticTagEkfWithin10cm) {
  sim::Scenario sc = testing::ScenarioFromFile(kScenarioDir + "/paper-room.toml");
  ASSERT_EQ(sc.tags.size(), 1u);
  sc.tags[0].motion.kind = sim::MotionKind::kStatic;
  sc.tags[0].motion.points = {Eigen::Vector3d(4.0, 4.5, 1.0)};
  const Eigen::Vector3d truth(4.0, 4.5, 1.0);
  sim::SiteOptions o;
  o.calibrated_antenna_delays = true;
  o.radio = sim::SiteRadio::kDw3000;
  sim::SimSite site(sc, o);
  testing::RecordingObserver rec;
  site.SetObserver(&rec);
  ASSERT_TRUE(site.Boot().ok());
  site.world().RunUntil(30 * sim::kPsPerS);
  site.SetObserver(nullptr);
  size_t checked = 0;
  double worst = 0, sum = 0;
  for (const auto& t : rec.tracks) {
    if (t.state.t_ns < 2'000'000'000) continue;
    const double err = (t.state.position.cast<double>() - truth).norm();
    worst = std::max(worst, err);
    sum += err;
    ++checked;
  }
  ASSERT_GT(checked, 250u);
  EXPECT_LT(worst, 0.10) << "mean " << sum / double(checked);
  EXPECT_LT(sum / double(checked), 0.05);
  EXPECT_EQ(rec.missing, 0u);
}

TEST(SimDw3000Radio, EveryBoardRunsTheDriver) {
  const sim::Scenario sc = testing::ScenarioFromFile(kScenarioDir + "/paper-room.toml");
  sim::SiteOptions o;
  o.radio = sim::SiteRadio::kDw3000;
  sim::SimSite site(sc, o);
  ASSERT_TRUE(site.Boot().ok());
  site.world().RunUntil(3 * sim::kPsPerS);
  for (size_t i = 0; i < site.size(); ++i) {
    sim::Dw3000SimBoard* d = site.dw3000(i);
    ASSERT_NE(d, nullptr);
    EXPECT_TRUE(d->driver().ready());
    EXPECT_TRUE(d->driver().health().ok()) << d->driver().health().message();
    EXPECT_EQ(d->driver().phy(), sc.phy) << i;
    EXPECT_GT(d->model()
                      .counters()
                      .fast_commands[static_cast<uint8_t>(drivers::dw3000::regs::FastCmd::kDtx)] +
                  d->model()
                      .counters()
                      .fast_commands[static_cast<uint8_t>(drivers::dw3000::regs::FastCmd::kTxW4r)] +
                  d->model()
                      .counters()
                      .fast_commands[static_cast<uint8_t>(drivers::dw3000::regs::FastCmd::kDtxW4r)],
              10u)
        << i;
    EXPECT_GT(d->model().counters().irq_edges, 10u) << i;
    EXPECT_EQ(d->model().counters().bad_transactions, 0u) << i;
    EXPECT_EQ(d->model().counters().ignored_commands, 0u) << i;
  }
}

TEST(SimDw3000Radio, UnpluggedModuleFailsBringUpWithTheValueRead) {
  const sim::Scenario sc = testing::ScenarioFromFile(kScenarioDir + "/paper-room.toml");
  sim::SiteOptions o;
  o.radio = sim::SiteRadio::kDw3000;
  // A module that stops answering (all ones on MISO) is named by a new bring-up.
  sim::SimSite site(sc, o);
  sim::Dw3000SimBoard* d = site.dw3000(2);
  ASSERT_NE(d, nullptr);
  d->model().faults().miso = sim::MisoFault::kAllOnes;
  const Status s = d->Init();
  EXPECT_EQ(s.code(), StatusCode::kNotFound);
  EXPECT_NE(std::string(s.message()).find("DEV_ID read 0xFFFFFFFF"), std::string::npos)
      << s.message();
}

}  // namespace
}  // namespace uwb
