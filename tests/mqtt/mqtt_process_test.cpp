// Issue 16, section 1: the MQTT publisher of a real uwbd (uwbsim boards in real time) against a real
// mosquitto broker started by the test on free loopback ports; the consumer is mosquitto_sub.
// Topics and payloads, the retained last position, the last will, the TLS listener, a wrong
// password, a broker killed and restarted (the publisher reconnects; ingest never stalls), the PANS
// layout.
#include <sys/resource.h>

#include <algorithm>
#include <cerrno>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <set>
#include <sstream>
#include <string>

#include "tests/mqtt/mqtt_test_util.h"

namespace uwb::testing {
namespace {

using Json = nlohmann::json;
const char* kPosition = R"(uwb/hall-a/tags/0x[0-9a-f]{16}/position)";

std::string NativeConfig(const Broker& b, const std::string& more = "") {
  return "site_id = \"hall-a\"\nmqtt_url = \"" + b.url() + "\"\n" + more;
}

// The nice value of the thread of process `pid` named `name` (/proc/<pid>/task/*/comm), or -100
// when there is no such thread.
int ThreadNice(pid_t pid, const std::string& name) {
  namespace fs = std::filesystem;
  for (const fs::directory_entry& task : fs::directory_iterator("/proc/" + std::to_string(pid) + "/task")) {
    std::ifstream comm(task.path() / "comm");
    std::string n;
    std::getline(comm, n);
    if (n != name) continue;
    std::ifstream stat(task.path() / "stat");
    std::string text((std::istreambuf_iterator<char>(stat)), std::istreambuf_iterator<char>());
    // Fields after the ")" that ends comm: state is field 3, nice is field 19.
    std::istringstream rest(text.substr(text.rfind(')') + 2));
    std::string field;
    for (int i = 3; i <= 19 && rest >> field; ++i) {
      if (i == 19) return std::stoi(field);
    }
  }
  return -100;
}

void ExpectNativePosition(const MqttMessage& m) {
  ASSERT_TRUE(m.json.is_object()) << m.payload;
  EXPECT_EQ(m.json.value("site", ""), "hall-a") << m.payload;
  EXPECT_EQ("uwb/hall-a/tags/" + m.json.value("tag_id", "") + "/position", m.topic);
  EXPECT_EQ(m.json.value("source", ""), "server") << m.payload;
  EXPECT_TRUE(std::regex_match(m.json.value("time", ""),
                               std::regex(R"(\d{4}-\d\d-\d\dT\d\d:\d\d:\d\d\.\d{3}Z)"))) << m.payload;
  ASSERT_TRUE(m.json["position"].is_object()) << m.payload;
  for (const char* k : {"x", "y", "z"}) EXPECT_TRUE(m.json["position"][k].is_number()) << m.payload;
  ASSERT_EQ(m.json["covariance_m2"].size(), 3u) << m.payload;
  EXPECT_EQ(m.json["covariance_m2"][0].size(), 3u) << m.payload;
  EXPECT_GT(m.json["covariance_m2"][0][0].get<double>(), 0.0) << m.payload;
  EXPECT_TRUE(m.json["accuracy_m"].is_number()) << m.payload;
  EXPECT_TRUE(m.json["quality"].is_number_integer()) << m.payload;
  EXPECT_TRUE(m.json.contains("server")) << m.payload;
  EXPECT_TRUE(m.json.contains("cross_check")) << m.payload;
}

TEST(MqttPublisher, TopicsPayloadsRetainedPositionAndLastWill) {
  Broker broker;
  broker.Start();
  Consumer all(broker, {"uwb/hall-a/#"});
  MqttSite live(NativeConfig(broker, "mqtt_ranges = 1\n"));
  live.Start();
  MqttMessage m;
  ASSERT_TRUE(all.WaitFor(kPosition, kMqttFirstMessage, &m)) << all.output() << live.site().process().output();
  ExpectNativePosition(m);
  const std::string tag = m.json.value("tag_id", "");
  // Ranges with diagnostics on the optional topic.
  ASSERT_TRUE(all.WaitFor(R"(uwb/hall-a/tags/0x[0-9a-f]{16}/ranges)", std::chrono::seconds(10), &m));
  ASSERT_TRUE(m.json["ranges"].is_array() && !m.json["ranges"].empty()) << m.payload;
  EXPECT_EQ(m.json["ranges"][0]["anchor_id"].get<std::string>().rfind("0x", 0), 0u) << m.payload;
  EXPECT_TRUE(m.json["ranges"][0]["range_m"].is_number()) << m.payload;
  EXPECT_TRUE(m.json["ranges"][0]["result"].is_string()) << m.payload;
  // Device status (retained; from the store every 2 s): the tag and the anchors, approved and online.
  ASSERT_TRUE(all.WaitFor("uwb/hall-a/devices/" + tag + "/status", std::chrono::seconds(10), &m)) << all.output();
  EXPECT_EQ(m.json.value("state", ""), "approved") << m.payload;
  EXPECT_EQ(m.json.value("role", ""), "tag") << m.payload;
  EXPECT_EQ(m.json.value("online", false), true) << m.payload;
  EXPECT_FALSE(m.json.value("firmware", "").empty()) << m.payload;
  ASSERT_TRUE(all.WaitFor(R"(uwb/hall-a/devices/0x[0-9a-f]{16}/status)", std::chrono::seconds(10), &m,
                          [](const MqttMessage& x) { return x.json.value("role", "") == "anchor"; }))
      << all.output();
  EXPECT_TRUE(m.json["config_revision"].is_number_integer()) << m.payload;
  // Gateway status "online".
  ASSERT_TRUE(all.WaitFor("uwb/hall-a/gateway/status", std::chrono::seconds(5), &m)) << all.output();
  EXPECT_EQ(m.json.value("state", ""), "online") << m.payload;
  EXPECT_EQ(m.json.value("site", ""), "hall-a") << m.payload;
  // /healthz names the MQTT state; /metrics counts what went out.
  const Json health = live.MqttHealth();
  EXPECT_EQ(health.value("state", ""), "connected") << health.dump();
  EXPECT_GT(live.Metric("uwbd_mqtt_published_total"), 0.0);
  EXPECT_EQ(live.Metric("uwbd_mqtt_connected"), 1.0);
  // The publisher's thread runs below the ingest threads: mqtt_thread_nice (default 10) above the
  // daemon's own nice value (the test may itself run niced), at most 19.
  errno = 0;
  const int daemon_nice = ::getpriority(PRIO_PROCESS, static_cast<id_t>(live.site().process().pid()));
  ASSERT_EQ(errno, 0);
  EXPECT_EQ(ThreadNice(live.site().process().pid(), "uwbd-mqtt"), std::min(19, daemon_nice + 10));
  // A consumer that connects later gets the last position and the gateway status as retained messages.
  Consumer late(broker, {"uwb/hall-a/tags/+/position", "uwb/hall-a/gateway/status"}, {"--retained-only", "-C", "2"});
  ASSERT_TRUE(late.WaitFor(kPosition, std::chrono::seconds(5), &m)) << late.output();
  EXPECT_TRUE(m.retained);
  EXPECT_EQ(m.json.value("tag_id", ""), tag);
  ASSERT_TRUE(late.WaitFor("uwb/hall-a/gateway/status", std::chrono::seconds(5), &m)) << late.output();
  EXPECT_TRUE(m.retained);
  EXPECT_EQ(m.json.value("state", ""), "online");
  // uwbd dies without a DISCONNECT: the broker publishes its last will, retained.
  const size_t before = all.size();
  live.site().process().Stop(SIGKILL);
  ASSERT_TRUE(all.WaitFor("uwb/hall-a/gateway/status", std::chrono::seconds(10), &m, {}, before)) << all.output();
  EXPECT_EQ(m.json.value("state", ""), "offline") << m.payload;
  Consumer after(broker, {"uwb/hall-a/gateway/status"}, {"--retained-only", "-C", "1"});
  ASSERT_TRUE(after.WaitFor("uwb/hall-a/gateway/status", std::chrono::seconds(5), &m)) << after.output();
  EXPECT_TRUE(m.retained);
  EXPECT_EQ(m.json.value("state", ""), "offline");
}

TEST(MqttPublisher, CleanStopPublishesOfflineAndPansLayoutMatchesPans) {
  Broker broker;
  broker.Start();
  Consumer all(broker, {"#"});
  MqttSite live("site_id = \"hall-a\"\nmqtt_url = \"" + broker.url() + "\"\nmqtt_topic_layout = \"pans\"\n");
  live.Start();
  MqttMessage m;
  ASSERT_TRUE(all.WaitFor(R"(dwm/node/[0-9a-f]{16}/uplink/location)", kMqttFirstMessage, &m))
      << all.output() << live.site().process().output();
  // Exactly PANS's shape: {"position":{"x","y","z","quality"},"superFrameNumber"}.
  ASSERT_TRUE(m.json.is_object()) << m.payload;
  EXPECT_EQ(m.json.size(), 2u) << m.payload;
  ASSERT_EQ(m.json["position"].size(), 4u) << m.payload;
  for (const char* k : {"x", "y", "z"}) EXPECT_TRUE(m.json["position"][k].is_number()) << m.payload;
  EXPECT_TRUE(m.json["position"]["quality"].is_number_integer()) << m.payload;
  EXPECT_TRUE(m.json["superFrameNumber"].is_number_integer()) << m.payload;
  // No native position topics in this layout.
  for (const auto& msg : all.Messages()) EXPECT_EQ(msg.topic.find("/tags/"), std::string::npos) << msg.topic;
  // SIGTERM: the gateway says offline itself before disconnecting (a clean DISCONNECT sends no will).
  const size_t before = all.size();
  EXPECT_EQ(live.site().Stop(), 0) << live.site().process().output();
  ASSERT_TRUE(all.WaitFor("uwb/hall-a/gateway/status", std::chrono::seconds(5), &m, {}, before)) << all.output();
  EXPECT_EQ(m.json.value("state", ""), "offline") << m.payload;
}

TEST(MqttPublisher, TlsListenerWithCaFile) {
  Broker broker;
  broker.EnableTls();
  broker.Start();
  Consumer all(broker, {"uwb/hall-a/#"});
  MqttSite live("site_id = \"hall-a\"\nmqtt_url = \"mqtts://localhost:" + std::to_string(broker.tls_port()) +
                "\"\nmqtt_ca_file = \"" + broker.ca_file() + "\"\n");
  live.Start();
  MqttMessage m;
  ASSERT_TRUE(all.WaitFor(kPosition, kMqttFirstMessage, &m)) << all.output() << live.site().process().output()
                                                             << broker.output();
  ExpectNativePosition(m);
  EXPECT_EQ(live.MqttHealth().value("state", ""), "connected");
}

TEST(MqttPublisher, TlsWithAnUntrustedCaNeverConnectsAndSaysSo) {
  Broker broker;
  broker.EnableTls();
  broker.Start();
  // A CA of its own that did not sign the broker's certificate.
  TempDir other("uwb_mqtt_other_ca");
  std::string cert, key;
  ASSERT_TRUE(MakeSelfSignedCert(other.path(), &cert, &key));
  UwbdSite site("site_id = \"hall-a\"\nmqtt_url = \"mqtts://localhost:" + std::to_string(broker.tls_port()) +
                "\"\nmqtt_ca_file = \"" + cert + "\"\n");
  site.Start();
  Json health;
  ASSERT_TRUE(WaitUntil(
      [&] {
        const Reply r = site.Get("/healthz", "");
        health = r.json.is_object() ? r.json["mqtt"] : Json();
        return health.is_object() && health.contains("last_error");
      },
      std::chrono::seconds(10)))
      << health.dump();
  EXPECT_NE(health.value("state", ""), "connected") << health.dump();
  EXPECT_NE(health.value("last_error", "").find("TLS"), std::string::npos) << health.dump();
  EXPECT_EQ(site.Get("/healthz", "").status, 200u);  // positioning is fine; MQTT is named, not fatal
}

TEST(MqttPublisher, WrongPasswordIsRefusedAndPositioningGoesOn) {
  Broker broker;
  broker.RequirePassword("gw", "right-password");
  broker.Start();
  TempDir secrets("uwb_mqtt_pw");
  std::ofstream(secrets.path() + "/wrong") << "wrong-password\n";
  std::ofstream(secrets.path() + "/right") << "right-password\n";
  MqttSite live(NativeConfig(broker, "mqtt_username = \"gw\"\nmqtt_password_file = \"" + secrets.path() +
                                         "/wrong\"\n"));
  live.Start();
  Json health;
  ASSERT_TRUE(WaitUntil(
      [&] {
        health = live.MqttHealth();
        return health.value("state", "") == "refused";
      },
      std::chrono::seconds(10)))
      << health.dump() << live.site().process().output();
  EXPECT_NE(health.value("last_error", "").find("not authori"), std::string::npos) << health.dump();
  // Positioning does not wait for MQTT: the hub keeps publishing while MQTT drops and counts.
  ASSERT_TRUE(WaitUntil([&] { return live.Metric("uwbd_hub_published_total") > 5; }, kMqttFirstMessage))
      << live.site().process().output();
  const double hub0 = live.Metric("uwbd_hub_published_total");
  std::this_thread::sleep_for(std::chrono::seconds(2));
  EXPECT_GT(live.Metric("uwbd_hub_published_total"), hub0);
  EXPECT_GT(live.Metric("uwbd_mqtt_dropped_total", "reason=\"disconnected\""), 0.0);
  EXPECT_GE(live.Metric("uwbd_mqtt_connects_total", "result=\"refused\""), 1.0);
  EXPECT_EQ(live.Metric("uwbd_mqtt_connected"), 0.0);
  // The right password (uwbd restarted with it) connects; the consumer needs it too.
  live.site().Stop();
  MqttSite right(NativeConfig(broker, "mqtt_username = \"gw\"\nmqtt_password_file = \"" + secrets.path() +
                                          "/right\"\n"));
  Consumer all(broker, {"uwb/hall-a/#"}, {"-u", "gw", "-P", "right-password"});
  right.Start();
  MqttMessage m;
  ASSERT_TRUE(all.WaitFor(kPosition, kMqttFirstMessage, &m)) << all.output() << right.site().process().output();
  ExpectNativePosition(m);
}

// Hub events reach <prefix>/events: a calibration run started over REST is seen going through its
// states to done, each message naming the site, the type and the run.
TEST(MqttPublisher, CalibrationRunStatesArePublishedAsEvents) {
  Broker broker;
  broker.Start();
  Consumer events(broker, {"uwb/hall-a/events"});
  MqttSite live(NativeConfig(broker));
  live.Start();
  // The run needs enrolled, configured anchors: retry the start while it is refused for that.
  uint32_t run_id = 0;
  std::string last;
  ASSERT_TRUE(WaitUntil(
      [&] {
        const Reply r = live.site().Admin(http::verb::post, "/v1/calibration/runs", R"({"rounds":3,"delays":true})");
        last = r.body;
        if (r.status == 200u) run_id = r.json.value("run_id", 0u);
        return run_id != 0;
      },
      std::chrono::seconds(60)))
      << last << live.site().process().output();
  auto calibration = [&](const char* state) {
    return [run_id, state](const MqttMessage& m) {
      return m.json.value("type", "") == "calibration" && m.json.value("run_id", 0u) == run_id &&
             m.json.value("state", "") == state;
    };
  };
  MqttMessage m;
  ASSERT_TRUE(events.WaitFor("uwb/hall-a/events", std::chrono::seconds(30), &m, calibration("collecting")))
      << events.output();
  EXPECT_EQ(m.json.value("site", ""), "hall-a") << m.payload;
  EXPECT_GT(m.json.value("config_revision", 0), 0) << m.payload;
  EXPECT_TRUE(std::regex_match(m.json.value("time", ""), std::regex(R"(\d{4}-\d\d-\d\dT.*Z)"))) << m.payload;
  ASSERT_TRUE(events.WaitFor("uwb/hall-a/events", std::chrono::seconds(30), &m, calibration("done")))
      << events.output() << live.site().process().output();
  EXPECT_TRUE(m.json.contains("complete")) << m.payload;
}

TEST(MqttPublisher, BrokerKilledAndRestartedReconnectsWhileIngestNeverStalls) {
  auto broker = std::make_unique<Broker>();
  broker->Start();
  const uint16_t port = broker->port();
  auto consumer = std::make_unique<Consumer>(*broker, std::vector<std::string>{"uwb/hall-a/#"});
  MqttSite live(NativeConfig(*broker));
  live.Start();
  ASSERT_TRUE(consumer->WaitFor(kPosition, kMqttFirstMessage)) << consumer->output() << live.site().process().output();
  broker->Kill();
  consumer.reset();
  // While the broker is gone (6 s), the hub's published count rises in every 1 s window.
  ASSERT_TRUE(WaitUntil([&] { return live.MqttHealth().value("state", "") != "connected"; }, std::chrono::seconds(5)));
  double last = live.Metric("uwbd_hub_published_total");
  for (int i = 0; i < 6; ++i) {
    std::this_thread::sleep_for(std::chrono::seconds(1));
    const double now = live.Metric("uwbd_hub_published_total");
    EXPECT_GT(now, last) << "ingest stalled in second " << i << " with the broker down";
    last = now;
  }
  EXPECT_GT(live.Metric("uwbd_mqtt_dropped_total", "reason=\"disconnected\""), 0.0);
  EXPECT_NE(live.MqttHealth().value("state", ""), "connected");
  // Same port again (a new process: retained messages are gone, persistence is off).
  // The Broker object keeps its directory; restart it on the port uwbd knows.
  broker->Start();
  ASSERT_EQ(broker->port(), port);
  Consumer again(*broker, {"uwb/hall-a/#"});
  // Backoff after ~6 s down is at most 8 s; allow 30 s (the backoff cap).
  MqttMessage m;
  ASSERT_TRUE(again.WaitFor(kPosition, std::chrono::seconds(30), &m)) << again.output() << live.site().process().output();
  ExpectNativePosition(m);
  EXPECT_EQ(live.MqttHealth().value("state", ""), "connected");
  EXPECT_GE(live.Metric("uwbd_mqtt_connects_total", "result=\"ok\""), 2.0);
}

}  // namespace
}  // namespace uwb::testing

namespace uwb::testing {
namespace {

// Issue 16, section 3: three gateways (each uwbd with its own uwbsim site) on one broker. A consumer
// on uwb/+/tags/+/position sees every tag of every site, each message naming its site.
TEST(MqttMultiSite, ThreeGatewaysOneBroker) {
  Broker broker;
  broker.Start();
  Consumer all(broker, {"uwb/+/tags/+/position"});
  const std::vector<std::string> sites{"north", "south", "west"};
  std::vector<std::unique_ptr<MqttSite>> live;
  for (const auto& s : sites) {
    live.push_back(std::make_unique<MqttSite>("site_id = \"" + s + "\"\nmqtt_url = \"" + broker.url() + "\"\n"));
    live.back()->Start();
  }
  for (const auto& s : sites) {
    MqttMessage m;
    ASSERT_TRUE(all.WaitFor("uwb/" + s + "/tags/0x[0-9a-f]{16}/position", kMqttFirstMessage, &m)) << all.output();
    EXPECT_EQ(m.json.value("site", ""), s) << m.payload;
  }
  // Every message carries the site of its topic; every site's tag was seen.
  std::set<std::string> seen;
  for (const auto& m : all.Messages()) {
    const std::string site = m.topic.substr(4, m.topic.find('/', 4) - 4);
    EXPECT_EQ(m.json.value("site", ""), site) << m.topic << " " << m.payload;
    seen.insert(site + "/" + m.json.value("tag_id", ""));
  }
  EXPECT_EQ(seen.size(), 3u);  // the scenario has one tag per site
  for (auto& l : live) EXPECT_EQ(l->site().Stop(), 0);
}

}  // namespace
}  // namespace uwb::testing
