#include "daemon/metrics/metrics_registry.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <stdexcept>
#include <thread>
#include <vector>

#include "daemon/metrics/process_metrics.h"

namespace uwb {
namespace {

TEST(MetricsRegistry, CounterAndGaugeExactText) {
  MetricsRegistry r;
  Counter& c = r.AddCounter("uwbd_packets_total", "Datagrams received.");
  Gauge& g = r.AddGauge("uwbd_queue_depth", "Items queued.");
  c.Increment();
  c.Increment(41);
  g.Set(-2.5);
  EXPECT_EQ(r.RenderPrometheus(),
            "# HELP uwbd_packets_total Datagrams received.\n"
            "# TYPE uwbd_packets_total counter\n"
            "uwbd_packets_total 42\n"
            "# HELP uwbd_queue_depth Items queued.\n"
            "# TYPE uwbd_queue_depth gauge\n"
            "uwbd_queue_depth -2.5\n");
}

TEST(MetricsRegistry, LabelsSortedAndEscaped) {
  MetricsRegistry r;
  CounterFamily& drops = r.AddCounterFamily("uwbd_drops_total", "Dropped \\ datagrams\nby reason.",
                                            {"reason", "source"});
  drops.WithLabels({"replayed", "a"}).Increment(3);
  drops.WithLabels({"bad \"mac\"\nx\\y", "b"}).Increment();
  // Same labels -> same child.
  drops.WithLabels({"replayed", "a"}).Increment();
  EXPECT_EQ(r.RenderPrometheus(),
            "# HELP uwbd_drops_total Dropped \\\\ datagrams\\nby reason.\n"
            "# TYPE uwbd_drops_total counter\n"
            "uwbd_drops_total{reason=\"bad \\\"mac\\\"\\nx\\\\y\",source=\"b\"} 1\n"
            "uwbd_drops_total{reason=\"replayed\",source=\"a\"} 4\n");
}

TEST(MetricsRegistry, LabelledFamilyWithoutChildrenRendersOnlyHeader) {
  MetricsRegistry r;
  r.AddGaugeFamily("uwbd_devices", "Devices by state.", {"state"});
  EXPECT_EQ(r.RenderPrometheus(),
            "# HELP uwbd_devices Devices by state.\n"
            "# TYPE uwbd_devices gauge\n");
}

TEST(MetricsRegistry, HistogramCumulativeBuckets) {
  MetricsRegistry r;
  HistogramFamily& f =
      r.AddHistogramFamily("uwbd_latency_seconds", "Latency.", {"stage"}, {0.001, 0.01, 0.1});
  Histogram& h = f.WithLabels({"ekf"});
  h.Observe(0.0005);
  h.Observe(0.001);  // le is inclusive
  h.Observe(0.05);
  h.Observe(7.0);
  EXPECT_EQ(r.RenderPrometheus(),
            "# HELP uwbd_latency_seconds Latency.\n"
            "# TYPE uwbd_latency_seconds histogram\n"
            "uwbd_latency_seconds_bucket{stage=\"ekf\",le=\"0.001\"} 2\n"
            "uwbd_latency_seconds_bucket{stage=\"ekf\",le=\"0.01\"} 2\n"
            "uwbd_latency_seconds_bucket{stage=\"ekf\",le=\"0.1\"} 3\n"
            "uwbd_latency_seconds_bucket{stage=\"ekf\",le=\"+Inf\"} 4\n"
            "uwbd_latency_seconds_sum{stage=\"ekf\"} 7.0515\n"
            "uwbd_latency_seconds_count{stage=\"ekf\"} 4\n");
}

TEST(MetricsRegistry, UnlabelledHistogram) {
  MetricsRegistry r;
  Histogram& h = r.AddHistogram("h_seconds", "H.", {1, 2});
  h.Observe(1.5);
  EXPECT_EQ(r.RenderPrometheus(),
            "# HELP h_seconds H.\n# TYPE h_seconds histogram\n"
            "h_seconds_bucket{le=\"1\"} 0\nh_seconds_bucket{le=\"2\"} 1\nh_seconds_bucket{le=\"+Inf\"} 1\n"
            "h_seconds_sum 1.5\nh_seconds_count 1\n");
}

TEST(MetricsRegistry, GaugeCallbackEvaluatedAtScrape) {
  MetricsRegistry r;
  double v = 1;
  r.AddGaugeCallback("cb", "Callback.", [&v] { return v; });
  v = 0.125;
  EXPECT_EQ(r.RenderPrometheus(), "# HELP cb Callback.\n# TYPE cb gauge\ncb 0.125\n");
}

TEST(MetricsRegistry, SpecialValues) {
  EXPECT_EQ(FormatMetricValue(std::numeric_limits<double>::infinity()), "+Inf");
  EXPECT_EQ(FormatMetricValue(-std::numeric_limits<double>::infinity()), "-Inf");
  EXPECT_EQ(FormatMetricValue(std::nan("")), "NaN");
  EXPECT_EQ(FormatMetricValue(1e-9), "1e-09");
  EXPECT_EQ(FormatMetricValue(0.1), "0.1");
  EXPECT_EQ(FormatMetricValue(1700000000.0), "1700000000");
  EXPECT_EQ(FormatMetricValue(-3.0), "-3");
  EXPECT_EQ(FormatMetricValue(1e300), "1e+300");
}

TEST(MetricsRegistry, RejectsBadRegistrations) {
  MetricsRegistry r;
  r.AddCounter("a_total", "A.");
  EXPECT_THROW(r.AddCounter("a_total", "again"), std::invalid_argument);
  EXPECT_THROW(r.AddGauge("0bad", "digit first"), std::invalid_argument);
  EXPECT_THROW(r.AddGauge("bad-name", "dash"), std::invalid_argument);
  EXPECT_THROW(r.AddGaugeFamily("g", "G.", {"__reserved"}), std::invalid_argument);
  EXPECT_THROW(r.AddGaugeFamily("g2", "G.", {"x", "x"}), std::invalid_argument);
  EXPECT_THROW(r.AddHistogramFamily("h", "H.", {"le"}, {1.0}), std::invalid_argument);
  EXPECT_THROW(r.AddHistogram("h3", "H.", {2.0, 1.0}), std::invalid_argument);
  CounterFamily& f = r.AddCounterFamily("f_total", "F.", {"reason"});
  EXPECT_THROW(f.WithLabels({}), std::invalid_argument);
  EXPECT_THROW(f.WithLabels({"a", "b"}), std::invalid_argument);
  // Failed registrations left nothing behind but the two good ones.
  EXPECT_EQ(r.RenderPrometheus(),
            "# HELP a_total A.\n# TYPE a_total counter\na_total 0\n"
            "# HELP f_total F.\n# TYPE f_total counter\n");
}

TEST(MetricsRegistry, ConcurrentIncrementsAreNotLost) {
  MetricsRegistry r;
  CounterFamily& f = r.AddCounterFamily("c_total", "C.", {"t"});
  Histogram& h = r.AddHistogram("h", "H.", {0.5});
  std::vector<std::thread> threads;
  for (int t = 0; t < 4; ++t) {
    threads.emplace_back([&f, &h, &r, t] {
      Counter& mine = f.WithLabels({t % 2 == 0 ? "even" : "odd"});
      for (int i = 0; i < 20000; ++i) {
        mine.Increment();
        h.Observe(1.0);
        if (i % 5000 == 0) (void)r.RenderPrometheus();
      }
    });
  }
  for (auto& th : threads) th.join();
  EXPECT_EQ(f.WithLabels({"even"}).value(), 40000u);
  EXPECT_EQ(f.WithLabels({"odd"}).value(), 40000u);
  EXPECT_EQ(h.bucket_count(1), 80000u);
  EXPECT_DOUBLE_EQ(h.sum(), 80000.0);
}

TEST(ProcessMetrics, RegistersUptimeAndBuildInfo) {
  MetricsRegistry r;
  RegisterProcessMetrics(&r, "1.2.3", std::chrono::steady_clock::now() - std::chrono::seconds(5),
                         std::chrono::system_clock::time_point(std::chrono::seconds(1700000000)));
  const std::string text = r.RenderPrometheus();
  EXPECT_NE(text.find("# TYPE uwbd_build_info gauge\nuwbd_build_info{version=\"1.2.3\",compiler=\""),
            std::string::npos);
  EXPECT_NE(text.find("\nuwbd_start_time_seconds 1700000000\n"), std::string::npos);
  const size_t at = text.find("\nuwbd_uptime_seconds ");
  ASSERT_NE(at, std::string::npos);
  const double uptime = std::stod(text.substr(at + 21));
  EXPECT_GE(uptime, 5.0);
  EXPECT_LT(uptime, 60.0);
  EXPECT_GT(ResidentMemoryBytes(), 1e5);
}

}  // namespace
}  // namespace uwb
