// Issue 16, section 2: uwbd's omlox-compatible location output, checked by a client written from the
// published omlox hub API v2 (omlox_Hub_API_2.0.0, https://omlox.com/fileadmin/api/omlox_Hub_API_2.0.0.json;
// the wrapper object, events, topics and WebSocket error codes as the omlox spec defines them and as
// e.g. github.com/wavecomtech/omlox-client-go websockets.go restates them):
//   wrapper  {"event", "topic", "subscription_id", "payload": [omlox objects], "params": {...}}
//   events   subscribe, subscribed, message, unsubscribe, unsubscribed, error
//   errors   10000 event type is unknown, 10001 unknown topic name, 10002 subscription failed,
//            10003 unsubscribe failed, 10004 not authorized, 10005 invalid payload data
//   Location position (GeoJSON Point), source, provider_type, provider_id, timestamp_generated (ISO
//            8601 UTC), crs, accuracy (m)
// Real uwbd + uwbsim processes; nothing from daemon/omlox is used here.
#include <cstdio>
#include <fstream>
#include <regex>
#include <set>

#include "tests/mqtt/mqtt_test_util.h"
#include "tests/support/fake_omlox_hub.h"

namespace uwb::testing {
namespace {

using Json = nlohmann::json;
using ::uwb::testing::FakeOmloxHub;
using ::uwb::testing::HubRequest;
namespace websocket = boost::beast::websocket;

// A minimal omlox WebSocket client: send a wrapper object, read the next one.
class OmloxClient {
 public:
  explicit OmloxClient(uint16_t port) : ws_(io_) {
    ws_.next_layer().connect({boost::asio::ip::make_address("127.0.0.1"), port});
    boost::beast::error_code ec;
    ws_.handshake("localhost", "/v2/ws/socket", ec);
    ok_ = !ec;
  }
  bool ok() const { return ok_; }
  void Send(const Json& wrapper) { ws_.write(boost::asio::buffer(wrapper.dump())); }
  void SendText(const std::string& text) { ws_.write(boost::asio::buffer(text)); }
  // The next wrapper object (null on timeout or close).
  Json Read(std::chrono::milliseconds limit = std::chrono::seconds(30)) {
    boost::beast::flat_buffer buf;
    boost::beast::error_code ec = boost::asio::error::would_block;
    ws_.async_read(buf, [&](boost::beast::error_code e, size_t) { ec = e; });
    io_.restart();
    io_.run_for(limit);
    if (ec == boost::asio::error::would_block) {
      boost::beast::get_lowest_layer(ws_).close();
      io_.restart();
      io_.run();
      return nullptr;
    }
    if (ec) return nullptr;
    const Json j = Json::parse(boost::beast::buffers_to_string(buf.data()), nullptr, false);
    return j.is_discarded() ? Json() : j;
  }
  // The next wrapper whose event is `event` (others skipped), null on timeout.
  Json ReadEvent(const std::string& event, std::chrono::milliseconds limit = std::chrono::seconds(30)) {
    const auto deadline = Clock::now() + limit;
    while (Clock::now() < deadline) {
      Json j = Read(std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now()));
      if (j.is_null()) return j;
      if (j.value("event", "") == event) return j;
    }
    return nullptr;
  }

 private:
  boost::asio::io_context io_;
  websocket::stream<boost::asio::ip::tcp::socket> ws_;
  bool ok_ = false;
};

// An omlox Location as the spec describes it.
void ExpectLocation(const Json& loc, const std::string& zone) {
  ASSERT_TRUE(loc.is_object()) << loc.dump();
  ASSERT_TRUE(loc["position"].is_object()) << loc.dump();
  EXPECT_EQ(loc["position"].value("type", ""), "Point") << loc.dump();
  ASSERT_TRUE(loc["position"]["coordinates"].is_array()) << loc.dump();
  EXPECT_GE(loc["position"]["coordinates"].size(), 2u) << loc.dump();
  for (const auto& c : loc["position"]["coordinates"]) EXPECT_TRUE(c.is_number()) << loc.dump();
  EXPECT_EQ(loc.value("source", ""), zone) << loc.dump();
  EXPECT_EQ(loc.value("provider_type", ""), "uwb") << loc.dump();
  EXPECT_TRUE(std::regex_match(loc.value("provider_id", ""), std::regex("([0-9A-F]{2}:){7}[0-9A-F]{2}"))) << loc.dump();
  EXPECT_TRUE(std::regex_match(loc.value("timestamp_generated", ""),
                               std::regex(R"(\d{4}-\d\d-\d\dT\d\d:\d\d:\d\d\.\d{3}Z)"))) << loc.dump();
  EXPECT_EQ(loc.value("crs", ""), "local") << loc.dump();
  ASSERT_TRUE(loc["accuracy"].is_number()) << loc.dump();
  EXPECT_GE(loc["accuracy"].get<double>(), 0.0);
}

class OmloxTest : public ::testing::Test {
 protected:
  void SetUp() override {
    live_.Start();
    viewer_ = live_.site().MakeToken("TOKEN_ROLE_VIEWER");
    ASSERT_FALSE(viewer_.empty());
    // Wait for the first location over REST.
    ASSERT_TRUE(WaitUntil(
        [&] {
          const Reply r = live_.site().Get("/v2/providers/locations", viewer_);
          return r.status == 200 && r.json.is_array() && !r.json.empty();
        },
        kMqttFirstMessage))
        << live_.site().process().output();
  }
  MqttSite live_{"site_id = \"zone-7\"\n"};
  std::string viewer_;
};

TEST_F(OmloxTest, RestLocationsAndOneProvider) {
  UwbdSite& site = live_.site();
  EXPECT_EQ(site.Get("/v2/providers/locations", "").status, 401u);
  EXPECT_EQ(site.Get("/v2/providers/locations", "uwb_000000000000_" + std::string(64, '0')).status, 401u);
  const Reply all = site.Get("/v2/providers/locations", viewer_);
  ASSERT_EQ(all.status, 200u) << all.body;
  ASSERT_TRUE(all.json.is_array());
  for (const auto& loc : all.json) ExpectLocation(loc, "zone-7");
  const std::string id = all.json[0]["provider_id"];
  const Reply one = site.Get("/v2/providers/" + id + "/location", viewer_);
  ASSERT_EQ(one.status, 200u) << one.body;
  ExpectLocation(one.json, "zone-7");
  EXPECT_EQ(one.json["provider_id"], id);
  EXPECT_EQ(site.Get("/v2/providers/00:00:00:00:00:00:00:99/location", viewer_).status, 404u);
  EXPECT_EQ(site.Get("/v2/providers/not-an-eui/location", viewer_).status, 400u);
}

TEST_F(OmloxTest, WebSocketSubscribeWithTokenGetsLocationUpdates) {
  OmloxClient c(live_.site().http_port());
  ASSERT_TRUE(c.ok());
  c.Send({{"event", "subscribe"}, {"topic", "location_updates"}, {"params", {{"token", viewer_}}}});
  const Json sub = c.Read();
  ASSERT_EQ(sub.value("event", ""), "subscribed") << sub.dump();
  EXPECT_EQ(sub.value("topic", ""), "location_updates");
  ASSERT_TRUE(sub["subscription_id"].is_number_integer()) << sub.dump();
  const int sid = sub["subscription_id"];
  for (int i = 0; i < 3; ++i) {
    const Json m = c.ReadEvent("message");
    ASSERT_TRUE(m.is_object()) << "no message";
    EXPECT_EQ(m.value("topic", ""), "location_updates");
    EXPECT_EQ(m.value("subscription_id", 0), sid);
    ASSERT_TRUE(m["payload"].is_array() && !m["payload"].empty()) << m.dump();
    ExpectLocation(m["payload"][0], "zone-7");
  }
  // Unsubscribe: acknowledged, then no more messages for it.
  c.Send({{"event", "unsubscribe"}, {"subscription_id", sid}});
  const Json un = c.ReadEvent("unsubscribed", std::chrono::seconds(5));
  ASSERT_TRUE(un.is_object());
  EXPECT_EQ(un.value("subscription_id", 0), sid);
  EXPECT_TRUE(c.Read(std::chrono::milliseconds(1500)).is_null());
}

TEST_F(OmloxTest, ProviderIdFilter) {
  const Reply all = live_.site().Get("/v2/providers/locations", viewer_);
  const std::string id = all.json[0]["provider_id"];
  OmloxClient match(live_.site().http_port()), other(live_.site().http_port());
  match.Send({{"event", "subscribe"}, {"topic", "location_updates"},
              {"params", {{"token", viewer_}, {"provider_id", id}}}});
  other.Send({{"event", "subscribe"}, {"topic", "location_updates"},
              {"params", {{"token", viewer_}, {"provider_id", "00:00:00:00:00:00:00:99"}}}});
  ASSERT_EQ(match.Read().value("event", ""), "subscribed");
  ASSERT_EQ(other.Read().value("event", ""), "subscribed");
  for (int i = 0; i < 3; ++i) {
    const Json m = match.ReadEvent("message");
    ASSERT_TRUE(m.is_object());
    EXPECT_EQ(m["payload"][0].value("provider_id", ""), id);
  }
  EXPECT_TRUE(other.Read(std::chrono::seconds(2)).is_null()) << "a filtered subscription got another provider";
}

TEST_F(OmloxTest, ErrorsUseTheStandardCodes) {
  OmloxClient c(live_.site().http_port());
  ASSERT_TRUE(c.ok());
  auto expect_error = [&](const Json& sent, int code) {
    c.Send(sent);
    const Json e = c.Read(std::chrono::seconds(5));
    EXPECT_EQ(e.value("event", ""), "error") << sent.dump() << " -> " << e.dump();
    EXPECT_EQ(e.value("code", 0), code) << sent.dump() << " -> " << e.dump();
    EXPECT_TRUE(e.contains("description")) << e.dump();
  };
  // No token, a wrong token: not authorized.
  expect_error({{"event", "subscribe"}, {"topic", "location_updates"}}, 10004);
  expect_error({{"event", "subscribe"}, {"topic", "location_updates"}, {"params", {{"token", "nope"}}}}, 10004);
  // Unknown event, unknown topic.
  expect_error({{"event", "dance"}, {"topic", "location_updates"}}, 10000);
  expect_error({{"event", "subscribe"}, {"topic", "fence_events"}, {"params", {{"token", viewer_}}}}, 10001);
  // A bad filter: subscription failed. Unknown subscription id: unsubscribe failed.
  expect_error({{"event", "subscribe"}, {"topic", "location_updates"},
                {"params", {{"token", viewer_}, {"provider_id", "tag-1"}}}},
               10002);
  expect_error({{"event", "unsubscribe"}, {"subscription_id", 4242}}, 10003);
  // Not a wrapper object at all: invalid payload.
  c.SendText("{not json");
  const Json e = c.Read(std::chrono::seconds(5));
  EXPECT_EQ(e.value("code", 0), 10005) << e.dump();
  // The connection still works after errors.
  c.Send({{"event", "subscribe"}, {"topic", "location_updates"}, {"params", {{"token", viewer_}}}});
  EXPECT_EQ(c.Read().value("event", ""), "subscribed");
}

// "Optionally, push to an external omlox hub (PUT /v2/providers/locations) when one is configured":
// a real uwbd pushes to a hub written from the spec (tests/support/fake_omlox_hub.h).
TEST(OmloxHubPushProcess, UwbdPutsEveryTagsLocationsToTheConfiguredHub) {
  FakeOmloxHub hub;
  const std::string token_file = ::testing::TempDir() + "/omlox-hub-token-" + std::to_string(::getpid());
  std::ofstream(token_file) << "hub-secret\n";
  MqttSite live("site_id = \"zone-8\"\nomlox_hub_url = \"http://127.0.0.1:" + std::to_string(hub.port()) +
                "/deephub\"\nomlox_hub_token_file = \"" + token_file + "\"\nomlox_hub_interval_ms = 100\n");
  live.Start();
  ASSERT_TRUE(WaitUntil(
      [&] {
        for (const HubRequest& r : hub.requests()) {
          const Json body = Json::parse(r.body, nullptr, false);
          if (body.is_array() && !body.empty()) return true;
        }
        return false;
      },
      kMqttFirstMessage))
      << live.site().process().output();
  // Let a few pushes happen, then check every one.
  const size_t first = hub.request_count();
  ASSERT_TRUE(WaitUntil([&] { return hub.request_count() >= first + 3; }, std::chrono::seconds(20)));
  std::set<std::string> providers;
  for (const HubRequest& r : hub.requests()) {
    EXPECT_EQ(r.method, "PUT");
    EXPECT_EQ(r.target, "/deephub/v2/providers/locations");
    EXPECT_EQ(r.authorization, "Bearer hub-secret");
    const Json body = Json::parse(r.body, nullptr, false);
    ASSERT_TRUE(body.is_array()) << r.body;
    for (const Json& loc : body) {
      ExpectLocation(loc, "zone-8");
      providers.insert(loc.value("provider_id", ""));
    }
  }
  // The same tags as uwbd's own omlox REST output.
  const std::string viewer = live.site().MakeToken("TOKEN_ROLE_VIEWER");
  const Reply all = live.site().Get("/v2/providers/locations", viewer);
  ASSERT_EQ(all.status, 200u);
  std::set<std::string> served;
  for (const Json& loc : all.json) served.insert(loc.value("provider_id", ""));
  EXPECT_EQ(providers, served);
  const Reply health = live.site().Get("/healthz", "");
  ASSERT_TRUE(health.json.contains("omlox_hub")) << health.body;
  EXPECT_EQ(health.json["omlox_hub"].value("state", ""), "ok") << health.body;
  EXPECT_GT(live.Metric("uwbd_omlox_hub_locations_total"), 0.0);
  std::remove(token_file.c_str());
}

}  // namespace
}  // namespace uwb::testing
