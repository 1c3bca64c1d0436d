// Issue 9: what an attacker on the same network (here: loopback) did to a real uwbd, replayed.
// Query parameters overriding path fields, invalid UTF-8, duplicate JSON keys, a revoked token's
// stream, and slow / half-open HTTP connections. (WebSocket sessions that leaked on close need
// live data: api_live_test.)
#include <gtest/gtest.h>

#include <cstdio>

#include "tests/api/api_test_util.h"

namespace uwb::testing {
namespace {

using V = http::verb;

size_t Count(const std::string& haystack, const std::string& needle) {
  size_t n = 0;
  for (size_t at = haystack.find(needle); at != std::string::npos; at = haystack.find(needle, at + 1)) ++n;
  return n;
}

class RobustnessTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    site_ = new UwbdSite(
        "http_max_connections = 100\nhttp_max_connections_per_source = 20\nhttp_header_timeout_ms = 1000\n");
    site_->Start();
  }
  static void TearDownTestSuite() {
    EXPECT_EQ(site_->Stop(), 0) << site_->process().output();
    delete site_;
    site_ = nullptr;
  }
  static UwbdSite* site_;
};
UwbdSite* RobustnessTest::site_ = nullptr;

// Item 3: DELETE /v1/tokens/000000000000?id=VICTIM revoked the victim's token.
TEST_F(RobustnessTest, QueryParametersDoNotOverridePathFields) {
  const std::string victim = site_->MakeToken("TOKEN_ROLE_VIEWER");
  const std::string victim_id = victim.substr(4, 12);
  Reply r = site_->Admin(V::delete_, "/v1/tokens/000000000000?id=" + victim_id);
  EXPECT_EQ(r.status, 400u) << r.body;
  EXPECT_NE(r.body.find("path"), std::string::npos) << r.body;
  EXPECT_EQ(site_->Get("/v1/devices", victim).status, 200u) << "the victim's token was revoked";

  ASSERT_EQ(site_->Admin(V::post, "/v1/anchors", R"({"id":"OTHER","x_m":1,"y_m":2,"z_m":3})").status, 200u);
  r = site_->Admin(V::delete_, "/v1/anchors/NOPE?id=OTHER");
  EXPECT_EQ(r.status, 400u) << r.body;
  EXPECT_EQ(site_->Admin(V::get, "/v1/anchors/OTHER").status, 200u) << "OTHER was deleted";

  // Every token creation and revocation is logged: who, which token.
  const std::string made_id = site_->MakeToken("TOKEN_ROLE_VIEWER").substr(4, 12);
  ASSERT_EQ(site_->Admin(V::delete_, "/v1/tokens/" + made_id).status, 200u);
  const std::string admin_id = site_->admin_token().substr(4, 12);
  EXPECT_TRUE(site_->process().WaitForOutput("revoked token " + made_id, std::chrono::seconds(10)))
      << site_->process().output();
  const std::string& log = site_->process().output();
  EXPECT_NE(log.find("created token " + made_id), std::string::npos) << log;
  EXPECT_NE(log.find("token " + made_id + " by token:" + admin_id), std::string::npos) << log;
}

// Item 5: GET /v1/anchors/%ff gave 500 before authentication and two libprotobuf log lines each.
TEST_F(RobustnessTest, InvalidUtf8IsA400WithoutALogFlood) {
  const size_t before = Count(site_->process().output(), "libprotobuf");
  for (int i = 0; i < 50; ++i) {
    Reply r = site_->Get("/v1/anchors/%ff", i % 2 ? site_->admin_token() : "");
    ASSERT_EQ(r.status, 400u) << r.body;
    ASSERT_TRUE(r.json.is_object()) << r.body;  // valid JSON although the path was not UTF-8
    EXPECT_NE(r.json.value("message", "").find("UTF-8"), std::string::npos) << r.body;
  }
  Reply q = site_->Admin(V::get, "/v1/positions?tag_id=1&source=%c0%af");
  EXPECT_EQ(q.status, 400u) << q.body;
  Reply b = site_->Admin(V::post, "/v1/anchors", "{\"id\":\"\xff\",\"x_m\":1}");
  EXPECT_EQ(b.status, 400u) << b.body;
  EXPECT_TRUE(b.json.is_object()) << b.body;
  // Client errors are logged, rate-limited: far fewer lines than requests, and no protobuf noise.
  ASSERT_TRUE(site_->process().WaitForOutput("client errors suppressed", std::chrono::seconds(10)))
      << site_->process().output();
  const std::string& log = site_->process().output();
  EXPECT_EQ(Count(log, "libprotobuf"), before) << log;
  EXPECT_LE(Count(log, "/v1/anchors/%ff"), 20u) << log;
}

// Item 9: duplicate JSON keys were accepted (the last one won).
TEST_F(RobustnessTest, DuplicateJsonKeysAreRefusedNamingTheKey) {
  Reply r = site_->Admin(V::post, "/v1/anchors", R"({"id":"DUP","x_m":1,"y_m":2,"z_m":3,"x_m":99})");
  EXPECT_EQ(r.status, 400u) << r.body;
  EXPECT_NE(r.json.value("message", "").find("duplicate JSON key 'x_m'"), std::string::npos) << r.body;
  EXPECT_EQ(site_->Admin(V::get, "/v1/anchors/DUP").status, 404u);
  r = site_->Admin(V::patch, "/v1/config/settings", R"({"rate_hz":10,"rate_hz":1000})");
  EXPECT_EQ(r.status, 400u) << r.body;
  EXPECT_NE(r.json.value("message", "").find("rate_hz"), std::string::npos) << r.body;
}

// Item 9: `GET //assets` answered 301 to "//assets/", which a browser reads as another host.
// (Covered without a web root by uwbd_static_files_test; here the router's fallback is absent.)

// Item 9: a revoked token's open WebSocket kept streaming.
TEST_F(RobustnessTest, RevokingATokenClosesItsOpenStreams) {
  const std::string viewer = site_->MakeToken("TOKEN_ROLE_VIEWER");
  unsigned status = 0;
  WsClient ws(site_->http_port(), "/v1/positions:watch", viewer, &status);
  ASSERT_TRUE(ws.ok());
  ASSERT_EQ(site_->Admin(V::delete_, "/v1/tokens/" + viewer.substr(4, 12)).status, 200u);
  // The stream carries no data here, so it ends only because of the revocation. 10 s bounds a
  // failure; the service checks the token at least every 200 ms (documented: within 1 s).
  EXPECT_EQ(ws.Read(std::chrono::seconds(10)), "");
  EXPECT_NE(ws.closed_reason().find("revoked"), std::string::npos) << ws.closed_reason();
}

// Item 6 (WebSocket sessions that leaked on close) needs messages flowing: api_live_test.

// A connection from `source` (a loopback address) to the HTTP port; -1 on failure.
int ConnectFrom(const std::string& source, uint16_t port) {
  const int fd = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  ::inet_pton(AF_INET, source.c_str(), &a.sin_addr);
  if (::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0) {
    ::close(fd);
    return -1;
  }
  sockaddr_in to{};
  to.sin_family = AF_INET;
  to.sin_port = htons(port);
  to.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  if (::connect(fd, reinterpret_cast<sockaddr*>(&to), sizeof to) != 0) {
    ::close(fd);
    return -1;
  }
  return fd;
}

// True when the server has closed `fd` (EOF or reset) within `limit`.
bool ClosedByServer(int fd, std::chrono::milliseconds limit) {
  pollfd p{fd, POLLIN, 0};
  if (::poll(&p, 1, static_cast<int>(limit.count())) <= 0) return false;
  char buf[256];
  return ::recv(fd, buf, sizeof buf, MSG_DONTWAIT) <= 0;
}

// Item 7: 512 half-open connections blocked /healthz, REST and WebSocket for 30 s. This site caps
// connections at 100 in total and 20 per source, and gives a request 1 s for its header; the
// attack opens 611 connections from 30 loopback addresses.
TEST_F(RobustnessTest, HalfOpenAndTricklingConnectionsDoNotLockOthersOut) {
  std::vector<int> attack;
  // One source opens far more than its share; 29 more sources together exceed the total (and
  // the 512 of the default setting, which the probe had filled).
  for (int i = 0; i < 60; ++i) attack.push_back(ConnectFrom("127.0.0.2", site_->http_port()));
  for (int s = 3; s <= 31; ++s) {
    for (int i = 0; i < 19; ++i) attack.push_back(ConnectFrom("127.0.0." + std::to_string(s), site_->http_port()));
  }
  // Half of the attack trickles a request header one byte at a time, the rest sends nothing.
  const std::string header = "GET /healthz HTTP/1.1\r\nHost: x\r\nX-Slow: ";
  const auto start = Clock::now();
  size_t byte = 0;
  auto trickle = [&] {
    for (size_t k = 0; k < attack.size(); k += 2) {
      if (attack[k] >= 0) (void)::send(attack[k], &header[byte % header.size()], 1, MSG_NOSIGNAL | MSG_DONTWAIT);
    }
    ++byte;
  };
  trickle();
  // Meanwhile /healthz, /metrics and the REST API answer a client from 127.0.0.1.
  for (int round = 0; round < 5; ++round) {
    trickle();
    EXPECT_EQ(site_->Get("/healthz", "").status, 200u) << "round " << round;
    EXPECT_EQ(site_->Get("/metrics", "").status, 200u) << "round " << round;
    EXPECT_EQ(site_->Admin(V::get, "/v1/anchors").status, 200u) << "round " << round;
    unsigned status = 0;
    WsClient ws(site_->http_port(), "/v1/positions:watch", site_->admin_token(), &status);
    EXPECT_TRUE(ws.ok()) << "round " << round << " status " << status;
  }
  // A trickled header does not extend its 1 s deadline: the server closes those connections
  // (10 s bounds a failure; the old server held them for its 30 s idle timeout).
  auto trickling_open = [&] {
    size_t n = 0;
    for (size_t k = 0; k < attack.size(); k += 2) {
      if (attack[k] >= 0 && !ClosedByServer(attack[k], std::chrono::milliseconds(0))) ++n;
    }
    return n;
  };
  while (trickling_open() > 0 && Clock::now() - start < std::chrono::seconds(10)) {
    trickle();
    std::this_thread::sleep_for(std::chrono::milliseconds(50));  // the attacker's pace: a byte per 50 ms
  }
  EXPECT_EQ(trickling_open(), 0u);
  for (int fd : attack) {
    if (fd >= 0) ::close(fd);
  }
  EXPECT_EQ(site_->Get("/healthz", "").status, 200u);
}

// Item 9: no warning when the HTTP or gRPC port was bound beyond loopback without TLS.
TEST(StartUpWarnings, ApiPortsBeyondLoopbackWithoutTlsAreWarnedAbout) {
  UwbdSite open_site("api_bind = \"0.0.0.0\"\n");  // listens on all interfaces; the test talks to 127.0.0.1 only
  open_site.Start();
  const std::string out = open_site.process().output();
  const std::string warning = " is reachable beyond this machine without TLS";
  EXPECT_NE(out.find("http port 0.0.0.0:" + std::to_string(open_site.http_port()) + warning), std::string::npos) << out;
  EXPECT_NE(out.find("grpc port 0.0.0.0:" + std::to_string(open_site.grpc_port()) + warning), std::string::npos) << out;
  EXPECT_EQ(open_site.Get("/healthz", "").status, 200u);
  EXPECT_EQ(open_site.Stop(), 0);

  UwbdSite loopback_site;  // the default: 127.0.0.1, no warning
  loopback_site.Start();
  const std::string& quiet = loopback_site.process().output();
  EXPECT_EQ(quiet.find("without TLS"), std::string::npos) << quiet;
  EXPECT_EQ(loopback_site.Stop(), 0);
}

}  // namespace
}  // namespace uwb::testing
