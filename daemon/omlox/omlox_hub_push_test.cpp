// OmloxHubPush against a fake omlox hub on loopback (tests/support/fake_omlox_hub.h): what is
// pushed, coalescing per tag, a hub that is down, refuses or closes every connection, and the
// settings' errors.
#include "daemon/omlox/omlox_hub_push.h"

#include <gtest/gtest.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <thread>

#include "daemon/hub/position_hub.h"
#include "daemon/metrics/metrics_registry.h"
#include "daemon/omlox/omlox_hub_component.h"
#include "tests/support/fake_omlox_hub.h"
#include "tests/support/tls_cert.h"

namespace uwb {
namespace {

using Json = nlohmann::json;
using testing::FakeOmloxHub;
using testing::HubRequest;

PositionUpdate Update(uint64_t tag, double x) {
  PositionUpdate u;
  u.tag_device_id = tag;
  u.t_ns = 1'800'000'000'000'000'000;
  u.server.valid = true;
  u.server.position_m = Vector3(x, 2.0, 1.0);
  u.server.covariance_m2 = Matrix3::Identity() * 0.01;
  return u;
}

template <typename F>
bool WaitFor(F f, std::chrono::milliseconds limit = std::chrono::seconds(10)) {
  const auto end = std::chrono::steady_clock::now() + limit;
  while (std::chrono::steady_clock::now() < end) {
    if (f()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return f();
}

// Every Location of every PUT so far, by provider_id (the last one wins).
std::map<std::string, Json> Pushed(const std::vector<HubRequest>& requests) {
  std::map<std::string, Json> out;
  for (const HubRequest& r : requests) {
    const Json body = Json::parse(r.body, nullptr, false);
    if (!body.is_array()) continue;
    for (const Json& loc : body) out[loc.value("provider_id", "")] = loc;
  }
  return out;
}

OmloxHubPushOptions Options(uint16_t port, const std::string& base = "") {
  OmloxHubPushOptions o;
  o.url = "http://127.0.0.1:" + std::to_string(port) + base;
  o.token = "hub-token";
  o.zone_id = "zone-9";
  o.interval = std::chrono::milliseconds(50);
  o.timeout = std::chrono::milliseconds(1000);
  return o;
}

TEST(OmloxHubUrl, ParsesSchemesPortsAndBasePaths) {
  auto a = ParseOmloxHubUrl("http://hub.local");
  ASSERT_TRUE(a.ok());
  EXPECT_FALSE(a->tls);
  EXPECT_EQ(a->host, "hub.local");
  EXPECT_EQ(a->port, 80);
  EXPECT_EQ(a->base_path, "");
  auto b = ParseOmloxHubUrl("https://10.0.0.5:8081/deephub/");
  ASSERT_TRUE(b.ok());
  EXPECT_TRUE(b->tls);
  EXPECT_EQ(b->port, 8081);
  EXPECT_EQ(b->base_path, "/deephub");
  auto c = ParseOmloxHubUrl("http://[::1]:9000");
  ASSERT_TRUE(c.ok());
  EXPECT_EQ(c->host, "::1");
  EXPECT_EQ(c->port, 9000);
  for (const char* bad : {"ftp://hub", "hub:80", "http://", "http://hub:0", "http://hub:70000", "http://hub:x",
                          "http://user:pw@hub", "http://hub/?q=1", "http://[::1"}) {
    auto r = ParseOmloxHubUrl(bad);
    EXPECT_FALSE(r.ok()) << bad;
    if (!r.ok()) {
      EXPECT_EQ(r.status().code(), StatusCode::kInvalidArgument) << bad;
    }
  }
}

TEST(OmloxHubPush, PutsTheLatestLocationOfEveryTagAsOmloxLocations) {
  FakeOmloxHub hub_server;
  MetricsRegistry metrics;
  PositionHub hub(&metrics);
  OmloxHubPush push(Options(hub_server.port(), "/hub/"), &hub, &metrics);
  ASSERT_TRUE(push.Start().ok());
  EXPECT_NE(push.HealthJson().find("\"waiting\""), std::string::npos);
  // Several updates of two tags inside one interval: each tag's last one is pushed.
  for (int i = 0; i <= 10; ++i) {
    hub.Publish(Update(0xdeca000000000001ULL, 1.0 + 0.1 * i));
    hub.Publish(Update(0xdeca000000000002ULL, 3.0 + 0.1 * i));
  }
  PositionUpdate none;  // no valid estimate: no Location
  none.tag_device_id = 0xdeca000000000003ULL;
  hub.Publish(none);
  ASSERT_TRUE(WaitFor([&] {
    const auto p = Pushed(hub_server.requests());
    return p.count("DE:CA:00:00:00:00:00:01") && p.count("DE:CA:00:00:00:00:00:02") &&
           std::abs(p.at("DE:CA:00:00:00:00:00:01")["position"]["coordinates"][0].get<double>() - 2.0) < 1e-6 &&
           std::abs(p.at("DE:CA:00:00:00:00:00:02")["position"]["coordinates"][0].get<double>() - 4.0) < 1e-6;
  })) << hub_server.request_count() << " requests";
  const auto requests = hub_server.requests();
  for (const HubRequest& r : requests) {
    EXPECT_EQ(r.method, "PUT");
    EXPECT_EQ(r.target, "/hub/v2/providers/locations");
    EXPECT_EQ(r.authorization, "Bearer hub-token");
    EXPECT_EQ(r.content_type, "application/json");
  }
  const auto pushed = Pushed(requests);
  EXPECT_EQ(pushed.size(), 2u) << "a tag without an estimate must not be pushed";
  const Json& loc = pushed.at("DE:CA:00:00:00:00:00:01");
  EXPECT_EQ(loc["position"]["type"], "Point");
  EXPECT_EQ(loc["source"], "zone-9");
  EXPECT_EQ(loc["provider_type"], "uwb");
  EXPECT_EQ(loc["crs"], "local");
  EXPECT_TRUE(loc["accuracy"].is_number());
  EXPECT_TRUE(loc["timestamp_generated"].is_string());
  // Coalesced: far fewer Locations than updates, the rest counted as superseded.
  size_t locations = 0;
  for (const HubRequest& r : requests) locations += Json::parse(r.body).size();
  EXPECT_LT(locations, 22u);
  EXPECT_EQ(push.locations_sent(), locations);
  const std::string text = metrics.RenderPrometheus();
  EXPECT_NE(text.find("uwbd_omlox_hub_superseded_total " + std::to_string(22 - locations)), std::string::npos) << text;
  EXPECT_NE(text.find("uwbd_omlox_hub_up 1"), std::string::npos);
  EXPECT_NE(push.HealthJson().find("\"ok\""), std::string::npos) << push.HealthJson();
  // One keep-alive connection for every request.
  EXPECT_EQ(hub_server.connections(), 1u);
  push.Stop();
}

TEST(OmloxHubPush, AHubThatIsDownGetsEveryTagsLatestLocationWhenItComesBack) {
  uint16_t port = 0;
  { FakeOmloxHub probe; port = probe.port(); }  // a free port with nothing listening
  MetricsRegistry metrics;
  PositionHub hub(&metrics);
  OmloxHubPush push(Options(port), &hub, &metrics);
  ASSERT_TRUE(push.Start().ok());
  hub.Publish(Update(0xdeca000000000001ULL, 1.0));
  hub.Publish(Update(0xdeca000000000002ULL, 2.0));
  ASSERT_TRUE(WaitFor([&] { return push.requests_failed() > 0; }));
  EXPECT_NE(push.HealthJson().find("\"failing\""), std::string::npos) << push.HealthJson();
  EXPECT_NE(push.HealthJson().find("connect"), std::string::npos) << push.HealthJson();
  hub.Publish(Update(0xdeca000000000001ULL, 1.5));  // newer while the hub is away
  FakeOmloxHub hub_server(port);
  ASSERT_TRUE(WaitFor([&] { return Pushed(hub_server.requests()).size() == 2; }, std::chrono::seconds(15)));
  const auto pushed = Pushed(hub_server.requests());
  EXPECT_DOUBLE_EQ(pushed.at("DE:CA:00:00:00:00:00:01")["position"]["coordinates"][0].get<double>(), 1.5);
  EXPECT_DOUBLE_EQ(pushed.at("DE:CA:00:00:00:00:00:02")["position"]["coordinates"][0].get<double>(), 2.0);
  ASSERT_TRUE(WaitFor([&] { return push.HealthJson().find("\"ok\"") != std::string::npos; }));
}

TEST(OmloxHubPush, ARefusingHubIsReportedWithItsStatusAndLosesNothing) {
  FakeOmloxHub hub_server;
  hub_server.set_status(401);
  MetricsRegistry metrics;
  PositionHub hub(&metrics);
  OmloxHubPush push(Options(hub_server.port()), &hub, &metrics);
  ASSERT_TRUE(push.Start().ok());
  hub.Publish(Update(0xdeca000000000001ULL, 1.0));
  ASSERT_TRUE(WaitFor([&] { return push.requests_failed() > 0; }));
  EXPECT_NE(push.HealthJson().find("HTTP 401"), std::string::npos) << push.HealthJson();
  EXPECT_EQ(push.locations_sent(), 0u);
  EXPECT_NE(metrics.RenderPrometheus().find("uwbd_omlox_hub_up 0"), std::string::npos);
  hub_server.set_status(200);
  ASSERT_TRUE(WaitFor([&] { return push.locations_sent() == 1; }, std::chrono::seconds(15)));
  // The accepted request carried the location the refused one had.
  const auto requests = hub_server.requests();
  ASSERT_GE(requests.size(), 2u);
  EXPECT_EQ(Json::parse(requests.back().body)[0]["provider_id"], "DE:CA:00:00:00:00:00:01");
}

TEST(OmloxHubPush, AHubThatClosesEveryConnectionStillGetsEveryPush) {
  FakeOmloxHub hub_server;
  hub_server.set_close_after_each(true);
  PositionHub hub(nullptr);
  OmloxHubPushOptions o = Options(hub_server.port());
  o.max_batch = 1;  // one request per tag: several requests per push
  OmloxHubPush push(o, &hub, nullptr);
  ASSERT_TRUE(push.Start().ok());
  for (uint64_t t = 1; t <= 3; ++t) hub.Publish(Update(0xdeca000000000000ULL + t, double(t)));
  ASSERT_TRUE(WaitFor([&] { return Pushed(hub_server.requests()).size() == 3; }));
  for (const HubRequest& r : hub_server.requests()) EXPECT_EQ(Json::parse(r.body).size(), 1u);
  EXPECT_EQ(push.requests_failed(), 0u);
  EXPECT_GE(hub_server.connections(), 3u);
}

TEST(OmloxHubPush, HttpsChecksTheHubsCertificateAgainstTheCaFile) {
  namespace fs = std::filesystem;
  const fs::path dir = fs::temp_directory_path() / ("omlox-hub-tls-" + std::to_string(::getpid()));
  fs::create_directories(dir);
  std::string cert, key;
  ASSERT_TRUE(testing::MakeSelfSignedCert(dir.string(), &cert, &key));
  FakeOmloxHub hub_server(0, cert, key);
  PositionHub hub(nullptr);
  // Trusted through the CA file: pushed, over one connection.
  OmloxHubPushOptions o = Options(hub_server.port());
  o.url = "https://localhost:" + std::to_string(hub_server.port());
  o.ca_file = cert;
  OmloxHubPush push(o, &hub, nullptr);
  ASSERT_TRUE(push.Start().ok());
  hub.Publish(Update(0xdeca000000000001ULL, 1.0));
  ASSERT_TRUE(WaitFor([&] { return push.locations_sent() == 1; })) << push.HealthJson();
  push.Stop();
  EXPECT_EQ(Pushed(hub_server.requests()).size(), 1u);
  // The system's CAs do not know the self-signed certificate: refused, and /healthz says why.
  OmloxHubPushOptions untrusted = o;
  untrusted.ca_file.clear();
  OmloxHubPush refused(untrusted, &hub, nullptr);
  ASSERT_TRUE(refused.Start().ok());
  hub.Publish(Update(0xdeca000000000001ULL, 2.0));
  ASSERT_TRUE(WaitFor([&] { return refused.requests_failed() > 0; }));
  EXPECT_NE(refused.HealthJson().find("TLS handshake"), std::string::npos) << refused.HealthJson();
  EXPECT_EQ(refused.locations_sent(), 0u);
  refused.Stop();
  EXPECT_EQ(hub_server.request_count(), 1u);
  fs::remove_all(dir);
}

TEST(OmloxHubPush, OptionsFromSettingsNameTheSetting) {
  namespace fs = std::filesystem;
  const fs::path dir = fs::temp_directory_path() / ("omlox-hub-test-" + std::to_string(::getpid()));
  fs::create_directories(dir);
  Settings s;
  s.site_id = "hall-b";
  s.omlox_hub_url = "https://hub.example:8443/api";
  s.omlox_hub_token_file = (dir / "token").string();
  std::ofstream(dir / "token") << "secret-token\r\nignored\n";
  OmloxHubPushOptions o;
  ASSERT_TRUE(OmloxHubPushOptionsFromSettings(s, &o).ok());
  EXPECT_EQ(o.token, "secret-token");
  EXPECT_EQ(o.zone_id, "hall-b");
  EXPECT_EQ(o.interval.count(), 200);
  auto fails = [&](Settings bad, const std::string& names) {
    OmloxHubPushOptions ignored;
    const Status st = OmloxHubPushOptionsFromSettings(bad, &ignored);
    EXPECT_FALSE(st.ok()) << names;
    EXPECT_NE(std::string(st.message()).find(names), std::string::npos) << st.message();
  };
  Settings missing = s;
  missing.omlox_hub_token_file = (dir / "absent").string();
  fails(missing, "omlox_hub_token_file");
  Settings empty_token = s;
  std::ofstream(dir / "empty") << "\n";
  empty_token.omlox_hub_token_file = (dir / "empty").string();
  fails(empty_token, "empty first line");
  Settings ca_on_http = s;
  ca_on_http.omlox_hub_url = "http://hub.example";
  ca_on_http.omlox_hub_ca_file = "/etc/ssl/ca.pem";
  fails(ca_on_http, "omlox_hub_ca_file");
  Settings bad_url = s;
  bad_url.omlox_hub_url = "hub.example";
  fails(bad_url, "omlox_hub_url");
  fs::remove_all(dir);
}

}  // namespace
}  // namespace uwb
