// mqtt_bench: the MQTT publisher (daemon/mqtt) against a real mosquitto that the bench starts on a
// free loopback port (needs /usr/sbin/mosquitto). Prints, does not assert:
//  0. the CPU time of a position message's topic + payload (NativePositionJson) on this thread;
//  1. full rate: `--tags` x `--hz` synthetic position updates/s into the PositionHub for `--seconds`
//     with the publisher attached: updates offered, messages published, dropped (by reason), and
//     what a subscriber received;
//  2. ingest side: hub Publish() throughput, as fast as one thread can go, for `--seconds` with the
//     MQTT publisher subscribed (and a broker consuming) against without it, same run, interleaved;
//  3. latency at half the full rate: hub Publish() -> on_message of a libmosquitto subscriber in this
//     process (CLOCK_REALTIME stamps in t_ns), p50/p99/max. The datagram -> hub part is measured by
//     gateway_bench; add the two for datagram -> consumer.
#include <time.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "bench/mqtt_bench_util.h"
#include "daemon/hub/position_hub.h"
#include "daemon/metrics/metrics_registry.h"
#include "daemon/mqtt/mqtt_payload.h"
#include "daemon/mqtt/mqtt_publisher.h"

namespace {

using Clock = std::chrono::steady_clock;

uwb::PositionUpdate Update(uint64_t tag) {
  uwb::PositionUpdate u;
  u.tag_device_id = 0xdeca000000000000ULL + tag;
  u.t_ns = uwb::bench::MqttRealtimeNs();
  u.server.valid = true;
  u.server.position_m = uwb::Vector3(1.0 + 0.001 * static_cast<double>(tag), 2.0, 1.0);
  u.server.covariance_m2 = uwb::Matrix3::Identity() * 0.005;
  return u;
}

// Publishes `rate` updates/s over `tags` tags for `seconds` (1 ms batches). Returns the updates offered.
uint64_t Paced(uwb::PositionHub& hub, int tags, int rate, double seconds) {
  const auto t0 = Clock::now();
  uint64_t sent = 0;
  uint64_t next_tag = 0;
  for (int64_t ms = 0;; ++ms) {
    const auto slot = t0 + std::chrono::milliseconds(ms);
    std::this_thread::sleep_until(slot);
    if (std::chrono::duration<double>(Clock::now() - t0).count() >= seconds) break;
    const uint64_t due = static_cast<uint64_t>(static_cast<double>(rate) * static_cast<double>(ms + 1) / 1000.0);
    for (; sent < due; ++sent) hub.Publish(Update(next_tag++ % static_cast<uint64_t>(tags)));
  }
  return sent;
}

// hub.Publish() calls per second for `seconds`, as fast as possible.
double Flat(uwb::PositionHub& hub, int tags, double seconds) {
  const auto t0 = Clock::now();
  uint64_t n = 0;
  while (std::chrono::duration<double>(Clock::now() - t0).count() < seconds) {
    for (int i = 0; i < 256; ++i) hub.Publish(Update(n++ % static_cast<uint64_t>(tags)));
  }
  return static_cast<double>(n) / std::chrono::duration<double>(Clock::now() - t0).count();
}

double ThreadCpuUs() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return 1e6 * static_cast<double>(ts.tv_sec) + 1e-3 * static_cast<double>(ts.tv_nsec);
}

// The publisher's formatting work per position message: topic + payload, CPU time on this thread.
void PayloadCost() {
  constexpr int kN = 20000;
  size_t bytes = 0;
  const double c0 = ThreadCpuUs();
  for (int i = 0; i < kN; ++i) {
    const uwb::PositionUpdate u = Update(static_cast<uint64_t>(i % 2000));
    bytes += uwb::NativePositionTopic("uwb/bench", u.tag_device_id).size() + uwb::NativePositionJson(u, "bench").size();
  }
  std::printf("position topic + payload: %.2f us CPU per message (%d messages, %zu bytes each on average)\n",
              (ThreadCpuUs() - c0) / kN, kN, bytes / kN);
}

}  // namespace

int main(int argc, char** argv) {
  int tags = 2000, hz = 10;
  double seconds = 5;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string k = argv[i];
    if (k == "--tags") tags = std::atoi(argv[i + 1]);
    else if (k == "--hz") hz = std::atoi(argv[i + 1]);
    else if (k == "--seconds") seconds = std::atof(argv[i + 1]);
  }
  const int full = tags * hz;
  PayloadCost();
  uwb::bench::BenchBroker broker;
  if (!broker.Start()) {
    std::fprintf(stderr, "mqtt_bench: cannot start /usr/sbin/mosquitto\n");
    return 1;
  }
  const uint16_t port = broker.port();
  uwb::bench::BenchConsumer consumer;
  if (!consumer.Start(port, "uwb/bench/tags/+/position")) {
    std::fprintf(stderr, "mqtt_bench: consumer cannot connect\n");
    return 1;
  }

  uwb::MetricsRegistry metrics;
  uwb::PositionHub hub(&metrics);
  uwb::MqttOptions o;
  o.url = "mqtt://127.0.0.1:" + std::to_string(port);
  o.host = "127.0.0.1";
  o.port = port;
  o.client_id = "bench-uwbd";
  o.site = "bench";
  o.prefix = "uwb/bench";
  o.version = "bench";
  auto publisher = std::make_unique<uwb::MqttPublisher>(o, &hub, &metrics);
  if (!publisher->Start().ok()) return 1;
  for (int i = 0; i < 50 && publisher->state() != uwb::MqttState::kConnected; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  std::printf("mqtt_bench: mosquitto on 127.0.0.1:%u, QoS 0, native layout, queue %zu, %d tags x %d Hz = %d updates/s\n",
              port, o.queue, tags, hz, full);

  // 1. Full rate.
  const uint64_t pub0 = publisher->published(), drop0 = publisher->dropped(), rx0 = consumer.received();
  const uint64_t offered = Paced(hub, tags, full, seconds);
  std::this_thread::sleep_for(std::chrono::milliseconds(1000));  // drain
  const uint64_t published = publisher->published() - pub0, dropped = publisher->dropped() - drop0;
  std::printf("full rate %.1f s: offered %llu (%.0f/s), published %llu, dropped %llu (%.2f %%), consumer received %llu\n",
              seconds, static_cast<unsigned long long>(offered), static_cast<double>(offered) / seconds,
              static_cast<unsigned long long>(published), static_cast<unsigned long long>(dropped),
              offered ? 100.0 * static_cast<double>(dropped) / static_cast<double>(offered) : 0.0,
              static_cast<unsigned long long>(consumer.received() - rx0));
  std::printf("%s", [&] {
    std::string out;
    const std::string text = metrics.RenderPrometheus();
    size_t pos = 0;
    while ((pos = text.find("uwbd_mqtt_dropped_total{", pos)) != std::string::npos) {
      const size_t end = text.find('\n', pos);
      out += "  " + text.substr(pos, end - pos) + "\n";
      pos = end;
    }
    return out;
  }().c_str());

  // 2. Ingest side: Publish() throughput, MQTT on (subscriber + broker) vs off, interleaved.
  std::vector<double> on, off;
  for (int round = 0; round < 3; ++round) {
    on.push_back(Flat(hub, tags, seconds / 5));
    publisher->Stop();
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
    off.push_back(Flat(hub, tags, seconds / 5));
    publisher = std::make_unique<uwb::MqttPublisher>(o, &hub, nullptr);
    (void)publisher->Start();
    for (int i = 0; i < 50 && publisher->state() != uwb::MqttState::kConnected; ++i) {
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
  }
  std::sort(on.begin(), on.end());
  std::sort(off.begin(), off.end());
  std::printf("hub Publish() throughput (median of 3 x %.1f s): MQTT on %.0f/s, off %.0f/s, on/off %.3f\n",
              seconds / 5, on[1], off[1], on[1] / off[1]);

  // 3. Latency at half the full rate.
  std::this_thread::sleep_for(std::chrono::milliseconds(1000));
  consumer.Record(true);
  const uint64_t half_offered = Paced(hub, tags, full / 2, seconds);
  std::this_thread::sleep_for(std::chrono::milliseconds(1000));
  consumer.Record(false);
  const std::vector<double> lat = consumer.Latencies();
  std::printf("half rate %d/s for %.1f s: offered %llu, received %zu; hub Publish -> on_message latency ms: "
              "p50 %.3f, p99 %.3f, max %.3f\n",
              full / 2, seconds, static_cast<unsigned long long>(half_offered), lat.size(), uwb::bench::MqttPct(lat, 0.5),
              uwb::bench::MqttPct(lat, 0.99), lat.empty() ? 0.0 : *std::max_element(lat.begin(), lat.end()));

  publisher->Stop();
  return 0;
}
