// Position history at gateway level: an in-process Gateway (real loopback UDP, real SQLite file)
// stores the positions a tag reports, in batches on its store thread; history older than the
// retention is deleted at start; a clean stop leaves every sample in the file.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <future>
#include <thread>

#include "core/protocol/protocol_init.h"
#include "daemon/hub/position_hub.h"
#include "daemon/ingest/gateway.h"
#include "daemon/metrics/metrics_registry.h"
#include "daemon/store/store.h"
#include "tests/gateway/gateway_rig.h"
#include "tests/gateway/test_board.h"

namespace uwb::testing {
namespace {

constexpr uint64_t kTag = 0x88;
constexpr int64_t kDayNs = 86'400'000'000'000;

int64_t RealNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::system_clock::now().time_since_epoch())
      .count();
}

std::vector<PositionRecord> TagHistory(Gateway& g) {
  auto p = std::make_shared<std::promise<std::vector<PositionRecord>>>();
  auto f = p->get_future();
  g.RunOnStore([p](Store& s) {
    auto r = s.QueryPositions(kTag, 0, INT64_MAX, 10000, PositionSource::kTag);
    p->set_value(r.ok() ? std::move(r).value() : std::vector<PositionRecord>{});
  });
  if (f.wait_for(std::chrono::seconds(5)) != std::future_status::ready) return {};
  return f.get();
}

double MetricValue(const MetricsRegistry& m, const std::string& series) {
  const std::string text = m.RenderPrometheus();
  const size_t at = text.find("\n" + series + " ");
  return at == std::string::npos ? -1 : std::stod(text.substr(at + series.size() + 2));
}

v1::Uplink PositionUplink(int i) {
  v1::Uplink u;
  v1::PositionReport* p = u.add_items()->mutable_position_report();
  p->set_timestamp_ns(uint64_t(i + 1) * 100'000'000);
  p->set_x_m(1.0f + 0.01f * float(i));
  p->set_y_m(2.0f);
  p->set_z_m(1.0f);
  p->set_cov_xx(0.01f);
  p->set_cov_yy(0.04f);
  p->set_cov_zz(0.09f);
  return u;
}

TEST(GatewayHistory, TagPositionsAreStoredAndOldHistoryPrunedAndDownsampled) {
  GatewayRig rig("uwbd-history");
  const std::string db = rig.dir.path() + "/uwbd.db";
  const int64_t t_start = RealNs();
  const int64_t recent_ns = t_start - 2 * kDayNs - (t_start % 1'000'000'000);  // on a whole second
  {
    auto store = Store::Open(db);
    ASSERT_TRUE(store.ok());
    PositionRecord old;
    old.tag_id = kTag;
    old.source = PositionSource::kTag;
    old.t_ns = t_start - 40 * kDayNs;  // beyond the 30-day retention
    PositionRecord recent = old;
    recent.t_ns = recent_ns;  // within it
    // Two more in the same second, older than the 24 h downsampling age: thinned to the earliest.
    PositionRecord thinned1 = recent, thinned2 = recent;
    thinned1.t_ns += 100'000'000;
    thinned2.t_ns += 200'000'000;
    ASSERT_TRUE((*store)->AppendPositions(std::vector<PositionRecord>{old, recent, thinned1, thinned2}).ok());
    ASSERT_TRUE((*store)->FlushPositions().ok());
  }
  rig.options.history_retention_days = 30;
  rig.options.history_batch_ms = 100;
  rig.options.history_downsample_ms = 1000;
  rig.options.history_downsample_after_hours = 24;
  auto g = std::make_unique<Gateway>(rig.options, rig.key, &rig.metrics, &rig.hub);
  const Status started = g->Start();
  ASSERT_TRUE(started.ok()) << started.ToString();

  TestBoard tag(kTag, 4, rig.key.public_key, g->udp_port());
  ASSERT_TRUE(tag.Send(tag.HelloFrame(v1::ROLE_TAG)));
  v1::DownlinkMessage m;
  ASSERT_TRUE(tag.ReceiveItem(v1::DownlinkMessage::kWelcome, &m, 2000));
  constexpr int kReports = 30;
  for (int i = 0; i < kReports; ++i) {
    ASSERT_TRUE(tag.Send(tag.SealedFrame(PositionUplink(i))));
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  // Written by the store thread within a few batch periods; the 40-day-old sample is gone, the
  // 2-day-old second is downsampled to one sample, the fresh 10 ms-apart reports are all kept.
  std::vector<PositionRecord> h;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(5);
  while (std::chrono::steady_clock::now() < deadline) {
    h = TagHistory(*g);
    if (h.size() == kReports + 1) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  ASSERT_EQ(h.size(), size_t(kReports + 1));
  EXPECT_EQ(h[0].t_ns, recent_ns);  // its two later neighbours in the same second were thinned
  for (int i = 0; i < kReports; ++i) {
    const PositionRecord& r = h[size_t(i) + 1];
    EXPECT_GE(r.t_ns, t_start);  // stamped with the gateway's receive time
    EXPECT_NEAR(r.x_m, 1.0 + 0.01 * i, 1e-6);
    EXPECT_NEAR(r.cov_m2[0], 0.01, 1e-7);
    EXPECT_NEAR(r.cov_m2[3], 0.04, 1e-7);
    EXPECT_NEAR(r.quality, std::sqrt(0.05), 1e-6);
  }

  // More reports, then a clean stop: every sample is in the file.
  for (int i = kReports; i < 2 * kReports; ++i) ASSERT_TRUE(tag.Send(tag.SealedFrame(PositionUplink(i))));
  const auto received = std::chrono::steady_clock::now() + std::chrono::seconds(5);
  while (MetricValue(rig.metrics, "uwbd_position_reports_total") < 2 * kReports &&
         std::chrono::steady_clock::now() < received) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  ASSERT_EQ(MetricValue(rig.metrics, "uwbd_position_reports_total"), 2 * kReports);
  g->Stop();
  g.reset();
  auto store = Store::Open(db);
  ASSERT_TRUE(store.ok());
  auto all = (*store)->QueryPositions(kTag, 0, INT64_MAX, 10000, PositionSource::kTag);
  ASSERT_TRUE(all.ok());
  EXPECT_EQ(all->size(), size_t(2 * kReports + 1));
  auto latest = (*store)->LatestPositions();
  ASSERT_TRUE(latest.ok());
  ASSERT_EQ(latest->size(), 1u);
  EXPECT_NEAR((*latest)[0].x_m, 1.0 + 0.01 * (2 * kReports - 1), 1e-6);
  store->reset();
}

}  // namespace
}  // namespace uwb::testing
