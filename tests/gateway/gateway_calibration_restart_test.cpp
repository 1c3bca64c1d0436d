// Calibration runs across a gateway restart (issue 13; docs/calibration.md "Runs kept across
// restarts"), deterministically on the gateway harness (real SQLite file, fake clock, in-memory
// network; tests/gateway/gateway_harness.h). Four anchors (TestBoards) are enrolled and surveyed;
// they answer the calibration revision with AnchorRangeReports of exact ranges. A run cut by a
// restart comes back FAILED, saying so, and the first revision after the restart has no plan; a
// DONE run comes back DONE and is accepted after the restart (boards ack the new revision); an
// accept is refused, naming the anchor, when the survey changed since the run. Tag calibrations
// likewise: one cut by a restart comes back FAILED; a DONE one is accepted after a restart, and
// refused when the tag's stored delay changed since it started.
#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <vector>

#include "core/ranging/range_bias.h"
#include "core/time/device_time.h"
#include "daemon/core/calibration_record.h"
#include "daemon/core/tag_calibration_record.h"
#include "tests/gateway/gateway_harness.h"

namespace uwb::testing {
namespace {

constexpr int64_t kMs = 1'000'000;
using Item = v1::DownlinkMessage;

struct Site {
  Site() {
    EXPECT_TRUE(ProtocolInit().ok());
    EXPECT_TRUE(GenerateKeyPair(&key).ok());
  }
  GatewayCoreOptions Options() const {
    GatewayCoreOptions o;
    o.registry.enroll = EnrollMode::kAuto;
    o.rate_limit = RateLimitOptions{1e6, 1e6, 1024};
    return o;
  }
  TempDir dir{"uwbd-calib-restart"};
  KeyPair key;
};

constexpr double kXyz[4][3] = {{0, 0, 2.0}, {6, 0, 2.3}, {6, 5, 2.6}, {0, 5, 2.9}};
uint64_t AnchorDevice(int i) { return 0xDECA000000000B00ull + uint64_t(i); }
std::string AnchorName(int i) { return "A" + std::to_string(i); }

v1::Uplink AckOf(uint32_t revision) {
  v1::Uplink up;
  auto* a = up.add_items()->mutable_config_ack();
  a->set_revision(revision);
  a->set_result(v1::CONFIG_RESULT_APPLIED);
  return up;
}

// Every board acks the newest ConfigPush it received; returns how many acked `revision`.
int AckPushes(GatewayHarness& g, std::vector<std::unique_ptr<TestBoard>>& boards, int64_t revision) {
  int acked = 0;
  for (auto& b : boards) {
    const auto pushes = g.Take(b->device_id(), Item::kConfigPush);
    if (pushes.empty()) continue;
    const uint32_t rev = pushes.back().config_push().revision();
    EXPECT_TRUE(b->Send(b->SealedFrame(AckOf(rev))));
    acked += rev == revision;
  }
  g.Pump();
  return acked;
}

// The boards (re)open sessions: Hello -> Challenge -> proof -> Welcome + ConfigPush, acked.
void Connect(GatewayHarness& g, std::vector<std::unique_ptr<TestBoard>>& boards) {
  for (auto& b : boards) {
    ASSERT_TRUE(b->Send(b->HelloFrame(v1::ROLE_ANCHOR)));
    g.Pump();
  }
  AckPushes(g, boards, g.core->revision());
}

// Enrols and surveys the four anchors (each bound to its board), every board acked the config.
void SetUpSite(GatewayHarness& g, std::vector<std::unique_ptr<TestBoard>>& boards, const KeyPair& key) {
  for (int i = 0; i < 4; ++i) {
    boards.push_back(std::make_unique<TestBoard>(AnchorDevice(i), uint8_t(20 + i), key.public_key, 0));
    g.Attach(*boards.back(), uint32_t(i + 1));
  }
  Connect(g, boards);
  for (int i = 0; i < 4; ++i) {
    AnchorEdit e;
    e.id = AnchorName(i);
    e.x_m = kXyz[i][0];
    e.y_m = kXyz[i][1];
    e.z_m = kXyz[i][2];
    e.antenna_delay_ticks = 16385;
    e.device_id = std::optional<uint64_t>(AnchorDevice(i));
    auto r = g.Control([&](GatewayCore& c, auto done) { c.UpsertAnchor(e, done); });
    ASSERT_TRUE(r.has_value() && r->ok()) << (r ? r->status().ToString() : "pending");
  }
  AckPushes(g, boards, g.core->revision());
  ASSERT_EQ(g.core->publisher().site_config().anchors_size(), 4);
}

// Starts a run (1 round, delays) and acks its calibration revision. Returns the run id.
uint32_t StartRun(GatewayHarness& g, std::vector<std::unique_ptr<TestBoard>>& boards) {
  CalibrationOptions o;
  o.rounds = 1;
  o.who = "alice";
  auto r = g.Control([&](GatewayCore& c, auto done) { c.StartCalibration(o, done); });
  EXPECT_TRUE(r.has_value() && r->ok()) << (r ? r->status().ToString() : "pending");
  if (!r || !r->ok()) return 0;
  EXPECT_TRUE(g.core->publisher().site_config().has_calibration());
  EXPECT_EQ(AckPushes(g, boards, g.core->revision()), 4);
  g.Run(100 * kMs, 50 * kMs);
  EXPECT_EQ(g.core->calibration()->state(), CalibrationState::kCollecting);
  return (*r)->calibration_run;
}

// Every anchor reports exact ranges to every other for each of its slots; the run solves.
void Range(GatewayHarness& g, std::vector<std::unique_ptr<TestBoard>>& boards, uint32_t run_id) {
  const uint32_t slots = g.core->calibration()->result().progress.plan.slots_per_initiator != 0
                             ? g.core->calibration()->result().progress.plan.slots_per_initiator
                             : g.core->calibration()->Progress(g.clock().now().mono_ns).plan.slots_per_initiator;
  ASSERT_GT(slots, 0u);
  for (uint32_t slot = 1; slot <= slots; ++slot) {
    for (int i = 0; i < 4; ++i) {
      v1::Uplink up;
      v1::AnchorRangeReport* rep = up.add_items()->mutable_anchor_range_report();
      rep->set_run_id(run_id);
      rep->set_round(slot);
      for (int j = 0; j < 4; ++j) {
        if (j == i) continue;
        const double d = std::sqrt(std::pow(kXyz[i][0] - kXyz[j][0], 2) + std::pow(kXyz[i][1] - kXyz[j][1], 2) +
                                   std::pow(kXyz[i][2] - kXyz[j][2], 2));
        v1::RangeMeasurement* m = rep->add_measurements();
        m->set_anchor_id(g.core->registry().Find(AnchorDevice(j))->record.short_address.value_or(0));
        m->set_range_m(float(d + 0.05));  // every board 21 ticks late
        m->set_rx_dbm(-80);
        m->set_status(v1::RANGE_STATUS_OK);
      }
      ASSERT_TRUE(boards[size_t(i)]->Send(boards[size_t(i)]->SealedFrame(up)));
    }
    g.Pump();
  }
  g.Run(200 * kMs, 50 * kMs);
  AckPushes(g, boards, g.core->revision());
}

TEST(GatewayCalibrationRestart, ARunCutByARestartComesBackFailedAndTheNormalScheduleIsRestored) {
  Site site;
  std::vector<std::unique_ptr<TestBoard>> boards;
  uint32_t run_id = 0;
  int64_t calibration_revision = 0;
  {
    GatewayHarness g(site.dir.path(), site.key, site.Options());
    ASSERT_NO_FATAL_FAILURE(SetUpSite(g, boards, site.key));
    run_id = StartRun(g, boards);
    ASSERT_NE(run_id, 0u);
    calibration_revision = g.core->revision();
    auto stored = g.store->GetCalibrationRun(run_id);
    ASSERT_TRUE(stored.ok()) << stored.status().ToString();
    EXPECT_EQ(stored->state, "pushing");  // written at the start (the core's state then)
    EXPECT_EQ(stored->who, "alice");
  }  // uwbd stops mid-run
  GatewayHarness g(site.dir.path(), site.key, site.Options());
  for (size_t i = 0; i < boards.size(); ++i) g.Attach(*boards[i], uint32_t(i + 1));
  // The first revision after the restart is built without the plan (ConfigPublisher::Load).
  EXPECT_GT(g.core->revision(), calibration_revision);
  EXPECT_FALSE(g.core->publisher().site_config().has_calibration());
  auto latest = g.store->LatestConfigRevision();
  ASSERT_TRUE(latest.ok());
  v1::ConfigPush pushed;
  ASSERT_TRUE(pushed.ParseFromArray(latest->config.data(), int(latest->config.size())));
  EXPECT_FALSE(pushed.has_calibration());
  ASSERT_NE(g.core->calibration(), nullptr);
  EXPECT_EQ(g.core->calibration()->run_id(), run_id);
  EXPECT_EQ(g.core->calibration()->state(), CalibrationState::kFailed);
  EXPECT_EQ(g.core->calibration()->result().progress.message, kRestartedDuringRunMessage);
  auto stored = g.store->GetCalibrationRun(run_id);
  ASSERT_TRUE(stored.ok());
  EXPECT_EQ(stored->state, "failed");
  EXPECT_EQ(stored->message, kRestartedDuringRunMessage);
  EXPECT_TRUE(stored->finished_at_ms.has_value());
  // Nothing to accept, and a new run can start (with another id).
  auto acc = g.Control([&](GatewayCore& c, auto done) { c.AcceptCalibration(run_id, {}, "op", done); });
  ASSERT_TRUE(acc.has_value());
  EXPECT_EQ(acc->status().code(), StatusCode::kFailedPrecondition);
  ASSERT_NO_FATAL_FAILURE(Connect(g, boards));
  const uint32_t second = StartRun(g, boards);
  EXPECT_NE(second, 0u);
  EXPECT_NE(second, run_id);
  EXPECT_EQ(g.store->ListCalibrationRuns()->size(), 2u);
}

TEST(GatewayCalibrationRestart, ADoneRunIsServedAndAcceptedAfterARestartAndRefusedWhenTheSurveyChanged) {
  Site site;
  std::vector<std::unique_ptr<TestBoard>> boards;
  uint32_t run_id = 0;
  std::vector<uint16_t> proposed;
  {
    GatewayHarness g(site.dir.path(), site.key, site.Options());
    ASSERT_NO_FATAL_FAILURE(SetUpSite(g, boards, site.key));
    run_id = StartRun(g, boards);
    ASSERT_NE(run_id, 0u);
    ASSERT_NO_FATAL_FAILURE(Range(g, boards, run_id));
    const CalibrationRun* run = g.core->calibration();
    ASSERT_EQ(run->state(), CalibrationState::kDone) << run->result().progress.message;
    for (const CalibrationAnchorResult& a : run->result().anchors) {
      EXPECT_TRUE(a.acceptable) << a.current.anchor_id << ": " << a.flag_names << " " << a.note;
      proposed.push_back(a.proposed_delay_ticks);
    }
    EXPECT_FALSE(g.core->publisher().site_config().has_calibration());
    auto stored = g.store->GetCalibrationRun(run_id);
    ASSERT_TRUE(stored.ok());
    EXPECT_EQ(stored->state, "done");
  }
  ASSERT_EQ(proposed.size(), 4u);
  // 5 cm too long on every pair, less the power bias the solver removes at -80 dBm: each board's
  // combined error (0.05 - b) / 4.69 mm, half of it per register.
  const double d_ticks = (0.05 - PowerRangeBiasM(-80)) / kMetresPerDeviceTick;
  for (uint16_t p : proposed) EXPECT_NEAR(double(p), 16385 + d_ticks / 2, 1.0) << d_ticks;

  GatewayHarness g(site.dir.path(), site.key, site.Options());
  for (size_t i = 0; i < boards.size(); ++i) g.Attach(*boards[i], uint32_t(i + 1));
  ASSERT_NO_FATAL_FAILURE(Connect(g, boards));
  const CalibrationRun* run = g.core->calibration();
  ASSERT_NE(run, nullptr);
  EXPECT_EQ(run->run_id(), run_id);
  ASSERT_EQ(run->state(), CalibrationState::kDone);
  ASSERT_EQ(run->result().anchors.size(), 4u);

  // The survey changed since the run: A3 got another board. Its accept (and accept-all) is refused
  // by name; nothing is written.
  AnchorEdit e;
  e.id = "A3";
  e.device_id = std::optional<uint64_t>(std::nullopt);
  auto r = g.Control([&](GatewayCore& c, auto done) { c.UpsertAnchor(e, done); });
  ASSERT_TRUE(r.has_value() && r->ok());
  AckPushes(g, boards, g.core->revision());
  const int64_t before = g.core->revision();
  r = g.Control([&](GatewayCore& c, auto done) { c.AcceptCalibration(run_id, {}, "bob", done); });
  ASSERT_TRUE(r.has_value());
  EXPECT_EQ(r->status().code(), StatusCode::kFailedPrecondition);
  EXPECT_NE(std::string(r->status().message()).find("anchor A3: its board changed since calibration run"),
            std::string::npos)
      << r->status().message();
  EXPECT_EQ(g.core->revision(), before);
  EXPECT_EQ(g.store->GetAnchor("A0")->fields.antenna_delay_ticks, 16385);

  // The others are accepted after the restart: one revision, every board acks it.
  r = g.Control([&](GatewayCore& c, auto done) { c.AcceptCalibration(run_id, {"A0", "A1", "A2"}, "bob", done); });
  ASSERT_TRUE(r.has_value());
  ASSERT_TRUE(r->ok()) << r->status().ToString();
  EXPECT_EQ(g.core->revision(), before + 1);
  EXPECT_EQ(AckPushes(g, boards, g.core->revision()), 4);
  for (const auto& b : boards) EXPECT_EQ(g.store->GetDevice(b->device_id())->acked_revision.value_or(0), g.core->revision());
  for (int i = 0; i < 3; ++i) {
    auto a = g.store->GetAnchor(AnchorName(i));
    EXPECT_EQ(a->fields.antenna_delay_ticks, proposed[size_t(i)]);
    auto hist = g.store->AnchorHistory(AnchorName(i));
    EXPECT_NE(hist->back().who.find("bob (calibration run " + std::to_string(run_id) + ")"), std::string::npos);
  }
  EXPECT_EQ(g.store->GetAnchor("A3")->fields.antenna_delay_ticks, 16385);
  auto stored = g.store->GetCalibrationRun(run_id);
  ASSERT_TRUE(stored.ok());
  EXPECT_EQ(stored->accepted, (std::vector<std::string>{"A0", "A1", "A2"}));
  EXPECT_EQ(stored->accepted_revision, g.core->revision());
}

// ---- tag calibrations (store table tag_calibrations, schema v12) ----

constexpr uint64_t kTagDevice = 0xDECA000000000C01ull;
const Eigen::Vector3d kPoint(3.0, 2.5, 1.0);

// Enrols the tag (auto-approved as a tag) at fake host 9.
TestBoard& AddTag(GatewayHarness& g, std::vector<std::unique_ptr<TestBoard>>& boards, const KeyPair& key) {
  boards.push_back(std::make_unique<TestBoard>(kTagDevice, uint8_t(40), key.public_key, 0));
  g.Attach(*boards.back(), 9);
  EXPECT_TRUE(boards.back()->Send(boards.back()->HelloFrame(v1::ROLE_TAG)));
  g.Pump();
  EXPECT_TRUE(boards.back()->Send(boards.back()->HelloFrame(v1::ROLE_TAG)));
  g.Pump();
  const GatewayDevice* d = g.core->registry().Find(kTagDevice);
  EXPECT_TRUE(d != nullptr && d->record.state == DeviceState::kApproved && d->record.role == DeviceRole::kTag);
  return *boards.back();
}

uint32_t StartTag(GatewayHarness& g) {
  TagCalibrationRequest req;
  req.tag = kTagDevice;
  req.point_m = kPoint;
  req.duration_s = 2;
  req.who = "carol";
  auto r = g.Control([&](GatewayCore& c, auto done) { c.StartTagCalibration(req, done); });
  EXPECT_TRUE(r.has_value() && r->ok()) << (r ? r->status().ToString() : "pending");
  return r && r->ok() ? (*r)->tag_calibration : 0;
}

// The tag's RangeReports at kPoint for `seconds`, 10 a second: every range 4.7 cm long (its delay
// about 20 ticks late, TX + RX), minus the power bias the tag subtracts.
void TagRanges(GatewayHarness& g, TestBoard& tag, double seconds) {
  for (int k = 0; k < int(seconds * 10); ++k) {
    std::vector<std::pair<uint32_t, float>> ranges;
    for (int i = 0; i < 4; ++i) {
      const double d = (Eigen::Vector3d(kXyz[i][0], kXyz[i][1], kXyz[i][2]) - kPoint).norm();
      ranges.push_back({g.core->registry().Find(AnchorDevice(i))->record.short_address.value_or(0),
                        float(d + 0.047 - PowerRangeBiasM(-80))});
    }
    ASSERT_TRUE(tag.Send(tag.SealedFrame(TestBoard::RangeUplink(uint32_t(k + 1), uint64_t(k) * 100'000'000, ranges))));
    g.Run(100 * kMs, 100 * kMs);
  }
}

TEST(GatewayCalibrationRestart, ATagCalibrationCutByARestartComesBackFailed) {
  Site site;
  std::vector<std::unique_ptr<TestBoard>> boards;
  uint32_t id = 0;
  {
    GatewayHarness g(site.dir.path(), site.key, site.Options());
    ASSERT_NO_FATAL_FAILURE(SetUpSite(g, boards, site.key));
    TestBoard& tag = AddTag(g, boards, site.key);
    id = StartTag(g);
    ASSERT_NE(id, 0u);
    ASSERT_NO_FATAL_FAILURE(TagRanges(g, tag, 0.5));
    auto stored = g.store->GetTagCalibration(id);
    ASSERT_TRUE(stored.ok()) << stored.status().ToString();
    EXPECT_EQ(stored->state, "collecting");
    EXPECT_EQ(stored->who, "carol");
  }  // uwbd stops while the tag's ranges are collected
  GatewayHarness g(site.dir.path(), site.key, site.Options());
  const TagCalibration* t = g.core->tag_calibration();
  ASSERT_NE(t, nullptr);
  EXPECT_EQ(t->id(), id);
  EXPECT_EQ(t->state(), TagCalibrationState::kFailed);
  EXPECT_EQ(t->message(), kRestartedDuringTagCalibration);
  auto stored = g.store->GetTagCalibration(id);
  ASSERT_TRUE(stored.ok());
  EXPECT_EQ(stored->state, "failed");
  EXPECT_TRUE(stored->finished_at_ms.has_value());
  auto acc = g.Control([&](GatewayCore& c, auto done) { c.AcceptTagCalibration(id, false, "op", done); });
  ASSERT_TRUE(acc.has_value());
  EXPECT_EQ(acc->status().code(), StatusCode::kFailedPrecondition);
}

TEST(GatewayCalibrationRestart, ADoneTagCalibrationIsAcceptedAfterARestartUnlessTheTagsDelayChanged) {
  Site site;
  std::vector<std::unique_ptr<TestBoard>> boards;
  uint32_t id = 0;
  uint16_t proposed = 0;
  {
    GatewayHarness g(site.dir.path(), site.key, site.Options());
    ASSERT_NO_FATAL_FAILURE(SetUpSite(g, boards, site.key));
    TestBoard& tag = AddTag(g, boards, site.key);
    id = StartTag(g);
    ASSERT_NE(id, 0u);
    ASSERT_NO_FATAL_FAILURE(TagRanges(g, tag, 2.5));
    const TagCalibration* t = g.core->tag_calibration();
    ASSERT_EQ(t->state(), TagCalibrationState::kDone) << t->message();
    proposed = t->result()->proposed_register_ticks;
    // 4.7 cm = a combined error of 2 x 0.047 / 4.69 mm = 20 ticks, within the solver's stated 3 sigma.
    EXPECT_NEAR(t->result()->delay_error_ticks, 2 * 0.047 / kMetresPerDeviceTick, 3 * t->result()->sigma_ticks);
    EXPECT_GT(proposed, 16385);
    auto stored = g.store->GetTagCalibration(id);
    ASSERT_TRUE(stored.ok());
    EXPECT_EQ(stored->state, "done");
    EXPECT_EQ(stored->current_delay_ticks, 16385);
  }
  // Meanwhile the tag's stored delay changed (another edit of the same database).
  {
    auto store = Store::Open(site.dir.path() + "/uwbd.db");
    ASSERT_TRUE(store.ok());
    ASSERT_TRUE((*store)->SetDeviceAntennaDelay(kTagDevice, 16400, "dave", "by hand").ok());
  }
  {
    GatewayHarness g(site.dir.path(), site.key, site.Options());
    const TagCalibration* t = g.core->tag_calibration();
    ASSERT_NE(t, nullptr);
    ASSERT_EQ(t->state(), TagCalibrationState::kDone) << "served again after the restart";
    ASSERT_NE(t->result(), nullptr);
    EXPECT_EQ(t->result()->proposed_register_ticks, proposed);
    EXPECT_EQ(t->anchors().size(), 4u);
    EXPECT_EQ(t->request().who, "carol");
    auto acc = g.Control([&](GatewayCore& c, auto done) { c.AcceptTagCalibration(id, false, "erin", done); });
    ASSERT_TRUE(acc.has_value());
    EXPECT_EQ(acc->status().code(), StatusCode::kFailedPrecondition);
    EXPECT_NE(std::string(acc->status().message()).find("the tag's delay changed since it started (16385 -> 16400"),
              std::string::npos)
        << acc->status().message();
    EXPECT_EQ(g.store->GetDevice(kTagDevice)->antenna_delay_ticks.value_or(0), 16400) << "nothing written";
    // Set back to where the calibration started: it is accepted after the restart.
    ASSERT_TRUE(g.store->SetDeviceAntennaDelay(kTagDevice, 16385, "dave", "by hand").ok());
  }
  GatewayHarness g(site.dir.path(), site.key, site.Options());
  auto acc = g.Control([&](GatewayCore& c, auto done) { c.AcceptTagCalibration(id, false, "erin", done); });
  ASSERT_TRUE(acc.has_value());
  ASSERT_TRUE(acc->ok()) << acc->status().ToString();
  EXPECT_EQ(g.store->GetDevice(kTagDevice)->antenna_delay_ticks.value_or(0), proposed);
  auto stored = g.store->GetTagCalibration(id);
  ASSERT_TRUE(stored.ok());
  EXPECT_TRUE(stored->accepted);
  EXPECT_GT(stored->settings_sequence, 0u);
  auto listed = g.store->ListTagCalibrations();
  ASSERT_TRUE(listed.ok());
  ASSERT_EQ(listed->size(), 1u);
  // A record read back is the calibration as stored.
  auto back = FromRecord(listed->front());
  ASSERT_TRUE(back.ok());
  EXPECT_TRUE((*back)->accepted());
  EXPECT_EQ((*back)->result()->proposed_register_ticks, proposed);
}

}  // namespace
}  // namespace uwb::testing
