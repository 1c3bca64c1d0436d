// HTTPS + wss on the HTTP port and TLS on the gRPC port of a real uwbd, with a self-signed
// certificate generated at run time (openssl CLI); plain HTTP and plaintext gRPC are refused.
#include <gtest/gtest.h>

#include "tests/api/api_test_util.h"
#include "uwb_client/client.h"

namespace uwb::testing {
namespace {

namespace api = ::uwb::v1::api;

// What a plain-HTTP client gets from the port: the first bytes of the answer ("" if none).
std::string PlainHttpAnswer(uint16_t port) {
  boost::asio::io_context io;
  boost::asio::ip::tcp::socket s(io);
  s.connect({boost::asio::ip::make_address("127.0.0.1"), port});
  const std::string req = "GET /healthz HTTP/1.1\r\nHost: localhost\r\n\r\n";
  boost::asio::write(s, boost::asio::buffer(req));
  std::string got;
  char buf[512];
  boost::beast::error_code ec;
  for (;;) {
    const size_t n = s.read_some(boost::asio::buffer(buf), ec);
    if (ec) break;
    got.append(buf, n);
  }
  return got;
}

TEST(TlsApi, HttpsWssAndGrpcTlsServeAndPlaintextIsRefused) {
  UwbdSite site;
  site.EnableTls();
  site.Start();
  EXPECT_NE(site.process().output().find("https listening on 127.0.0.1:" + std::to_string(site.http_port())),
            std::string::npos)
      << site.process().output();
  EXPECT_NE(site.process().output().find("(TLS)"), std::string::npos);

  // REST over HTTPS, verified against the self-signed root and the name "localhost".
  EXPECT_EQ(site.Get("/healthz", "").status, 200u);
  Reply c = site.Admin(http::verb::post, "/v1/anchors", R"({"id":"T1","x_m":1,"y_m":2,"z_m":3})");
  ASSERT_EQ(c.status, 200u) << c.body;
  Reply l = site.Admin(http::verb::get, "/v1/anchors");
  ASSERT_EQ(l.status, 200u) << l.body;
  EXPECT_EQ(l.json["anchors"][0]["id"], "T1");
  EXPECT_EQ(site.Get("/v1/anchors", "").status, 401u);

  // wss: the stream opens over TLS; a refused call is still a plain (TLS) HTTP error.
  unsigned status = 0;
  WsClient wss(site.http_port(), "/v1/positions:watch", site.admin_token(), &status, site.cert_file());
  EXPECT_TRUE(wss.ok());
  EXPECT_EQ(status, 101u);
  wss.Close();
  WsClient anon(site.http_port(), "/v1/positions:watch", "", &status, site.cert_file());
  EXPECT_FALSE(anon.ok());
  Reply refused = site.Get("/v1/positions:watch", "");  // the refusal, read over HTTPS
  EXPECT_EQ(refused.status, 401u) << refused.body;
  EXPECT_EQ(refused.json.value("grpc_code", ""), "UNAUTHENTICATED") << refused.body;

  // Plain HTTP on the HTTPS port: no HTTP answer, the connection is dropped.
  const std::string plain = PlainHttpAnswer(site.http_port());
  EXPECT_EQ(plain.rfind("HTTP/", 0), std::string::npos) << plain;
  // Plain ws on it fails too.
  WsClient plain_ws(site.http_port(), "/v1/positions:watch", site.admin_token(), &status);
  EXPECT_FALSE(plain_ws.ok());
  EXPECT_EQ(site.Get("/healthz", "").status, 200u);  // still serving

  // gRPC through the C++ SDK with the root certificate.
  client::ConnectOptions o;
  o.target = "127.0.0.1:" + std::to_string(site.grpc_port());
  o.token = site.admin_token();
  o.tls = true;
  o.tls_ca_file = site.cert_file();
  o.tls_server_name = "localhost";
  auto tls = client::Client::Connect(o);
  ASSERT_NE(tls, nullptr);
  std::vector<api::Anchor> anchors;
  grpc::Status st = tls->ListAnchors(&anchors);
  ASSERT_TRUE(st.ok()) << st.error_message();
  ASSERT_EQ(anchors.size(), 1u);
  EXPECT_EQ(anchors[0].id(), "T1");
  // Plaintext gRPC to the TLS port fails; so does TLS without the root (system roots only).
  client::ConnectOptions plain_opts = o;
  plain_opts.tls = false;
  plain_opts.timeout = std::chrono::milliseconds(2000);
  EXPECT_EQ(client::Client::Connect(plain_opts)->ListAnchors(&anchors).error_code(), grpc::StatusCode::UNAVAILABLE);
  client::ConnectOptions no_root = o;
  no_root.tls_ca_file.clear();
  no_root.timeout = std::chrono::milliseconds(2000);
  EXPECT_EQ(client::Client::Connect(no_root)->ListAnchors(&anchors).error_code(), grpc::StatusCode::UNAVAILABLE);
  std::string error;
  client::ConnectOptions missing = o;
  missing.tls_ca_file = site.dir() + "/nope.pem";
  EXPECT_EQ(client::Client::Connect(missing, &error), nullptr);
  EXPECT_NE(error.find("nope.pem"), std::string::npos) << error;
  EXPECT_EQ(site.Stop(), 0) << site.process().output();
}

TEST(TlsApi, UnusableCertificateFilesStopStartUpWithAClearError) {
  TempDir dir("uwb_tls_bad");
  std::string cert, key;
  ASSERT_TRUE(MakeSelfSignedCert(dir.path(), &cert, &key));
  std::string other_cert, other_key;
  TempDir dir2("uwb_tls_bad2");
  ASSERT_TRUE(MakeSelfSignedCert(dir2.path(), &other_cert, &other_key));
  struct Case {
    std::string extra;
    std::string expect;
  };
  const std::vector<Case> cases = {
      {"http_tls_cert = \"" + cert + "\"\nhttp_tls_key = \"" + dir.path() + "/missing.pem\"\n",
       "http: tls: cannot load private key " + dir.path() + "/missing.pem"},
      {"http_tls_cert = \"" + cert + "\"\n", "http: tls: both a certificate and a key file are needed"},
      {"http_tls_cert = \"" + cert + "\"\nhttp_tls_key = \"" + other_key + "\"\n", "http: tls: cannot load private key " + other_key},
      {"http_tls_cert = \"" + key + "\"\nhttp_tls_key = \"" + key + "\"\n", "http: tls: cannot load certificate chain " + key},
  };
  for (const auto& c : cases) {
    UwbdSite site(c.extra);
    std::ofstream(site.dir() + "/uwbd.toml") << "state_dir = \"" << site.state_dir() << "\"\nhttp_port = "
                                             << site.http_port() << "\ngrpc_port = " << site.grpc_port()
                                             << "\nudp_port = " << site.udp_port() << "\n" << c.extra;
    ChildProcess uwbd(UWBD_BINARY, {"--config", site.dir() + "/uwbd.toml"});
    EXPECT_EQ(uwbd.WaitExit(std::chrono::seconds(30)), 1) << uwbd.output();
    EXPECT_NE(uwbd.output().find("start-up failed: " + c.expect), std::string::npos) << c.expect << "\n"
                                                                                      << uwbd.output();
  }
}

}  // namespace
}  // namespace uwb::testing
