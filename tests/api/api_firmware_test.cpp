// The firmware repository through a real uwbd (issue 14): `uwbctl firmware keygen` and `sign` make a
// release key and images, uwbd trusts the key (ota_release_keys), the images go up over a real
// loopback socket as a streamed POST /v1/firmware and through `uwbctl firmware upload` (gRPC client
// stream), and come back from GET /v1/firmware, `uwbctl firmware list` and the state directory.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>

#include "tests/api/api_test_util.h"

namespace uwb::testing {
namespace {

namespace fs = std::filesystem;

int RunUwbctl(const std::string& args, std::string* out) { return RunCapture(UWBCTL_BINARY, args, out); }

std::string ReadFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

void WriteFile(const std::string& path, const std::string& bytes) {
  std::ofstream(path, std::ios::binary) << bytes;
}

// POST /v1/firmware with `body` as application/octet-stream (or `content_type`).
Reply Post(const UwbdSite& site, const std::string& body, const std::string& token,
           const std::string& content_type = "application/octet-stream") {
  boost::asio::io_context io;
  boost::asio::ip::tcp::socket s(io);
  s.connect({boost::asio::ip::make_address("127.0.0.1"), site.http_port()});
  http::request<http::string_body> req(http::verb::post, "/v1/firmware", 11);
  req.set(http::field::host, "localhost");
  if (!token.empty()) req.set(http::field::authorization, "Bearer " + token);
  req.set(http::field::content_type, content_type);
  req.body() = body;
  req.prepare_payload();
  http::write(s, req);
  boost::beast::flat_buffer buf;
  http::response<http::string_body> res;
  http::read(s, buf, res);
  Reply r;
  r.status = res.result_int();
  r.body = res.body();
  r.json = Json::parse(r.body, nullptr, false);
  if (r.json.is_discarded()) r.json = nullptr;
  return r;
}

// Only the header of a POST whose Content-Length is `length` (no body is sent).
unsigned PostHeaderOnly(const UwbdSite& site, uint64_t length, const std::string& token, std::string* body) {
  boost::asio::io_context io;
  boost::asio::ip::tcp::socket s(io);
  s.connect({boost::asio::ip::make_address("127.0.0.1"), site.http_port()});
  const std::string head = "POST /v1/firmware HTTP/1.1\r\nHost: localhost\r\nAuthorization: Bearer " + token +
                           "\r\nContent-Type: application/octet-stream\r\nContent-Length: " + std::to_string(length) +
                           "\r\n\r\n";
  boost::asio::write(s, boost::asio::buffer(head));
  boost::beast::flat_buffer buf;
  http::response<http::string_body> res;
  boost::beast::error_code ec;
  http::read(s, buf, res, ec);
  if (ec) return 0;
  *body = res.body();
  return res.result_int();
}

size_t FilesIn(const std::string& dir, const std::string& ext) {
  size_t n = 0;
  for (const auto& e : fs::directory_iterator(dir)) n += e.is_regular_file() && (ext.empty() || e.path().extension() == ext);
  return n;
}

TEST(FirmwareApi, KeygenSignUploadListDeleteOverRestAndUwbctl) {
  UwbdSite site;
  const std::string d = site.dir();
  std::string out;
  // Release keys and images, offline.
  ASSERT_EQ(RunUwbctl("firmware keygen --out " + d + "/release", &out), 0) << out;
  EXPECT_EQ(fs::status(d + "/release").permissions() & fs::perms::all, fs::perms::owner_read | fs::perms::owner_write);
  ASSERT_TRUE(fs::exists(d + "/release.pub"));
  out.clear();
  EXPECT_NE(RunUwbctl("firmware keygen --out " + d + "/release", &out), 0) << "a release key is never overwritten";
  out.clear();
  ASSERT_EQ(RunUwbctl("firmware keygen --out " + d + "/other", &out), 0) << out;
  std::string payload(1536 * 1024, '\0');  // above the buffered routes' 1 MiB body limit
  for (size_t i = 0; i < payload.size(); ++i) payload[i] = char((i * 7919) >> 3);
  WriteFile(d + "/app.bin", payload);
  out.clear();
  ASSERT_EQ(RunUwbctl("firmware sign --key " + d + "/release --version 1.2.3 --hardware-revision 1 --security-version 5 " +
                          d + "/app.bin " + d + "/good.uwbi",
                      &out),
            0)
      << out;
  out.clear();
  ASSERT_EQ(RunUwbctl("firmware sign --key " + d + "/other --version 1.2.4 " + d + "/app.bin " + d + "/untrusted.uwbi", &out), 0);
  out.clear();
  ASSERT_EQ(RunUwbctl("firmware sign --key " + d + "/release --version 1.2.5 --hardware-revision 9 " + d + "/app.bin " + d +
                          "/hw9.uwbi",
                      &out),
            0);
  out.clear();
  EXPECT_EQ(RunUwbctl("firmware sign --key " + d + "/release --version 1.2 " + d + "/app.bin " + d + "/x.uwbi", &out), 2)
      << out;
  const std::string good = ReadFile(d + "/good.uwbi");
  ASSERT_EQ(good.size(), 160 + payload.size());

  site.AddConfig("ota_release_keys = \"" + d + "/release.pub\"\nota_hardware_revisions = \"1, 2\"\n");
  site.Start();
  const std::string op = site.MakeToken("TOKEN_ROLE_OPERATOR");
  const std::string viewer = site.MakeToken("TOKEN_ROLE_VIEWER");
  const std::string fw = site.state_dir() + "/firmware";

  // Refusals over REST: each names its reason; nothing is kept.
  // (Refused from the header, before the body is read, and the connection closed: a small body, so
  // the client has written it all before the answer.)
  const std::string small = good.substr(0, 2000);
  EXPECT_EQ(Post(site, small, "").status, 401u);
  EXPECT_EQ(Post(site, small, viewer).status, 403u);
  EXPECT_EQ(Post(site, small, op, "application/json").status, 415u);
  Reply r = Post(site, ReadFile(d + "/untrusted.uwbi"), op);
  EXPECT_EQ(r.status, 400u) << r.body;
  EXPECT_NE(r.body.find("image signer is not a trusted release key"), std::string::npos) << r.body;
  r = Post(site, ReadFile(d + "/hw9.uwbi"), op);
  EXPECT_EQ(r.status, 400u);
  EXPECT_NE(r.body.find("hardware revision: 9, this site's boards are 1, 2"), std::string::npos) << r.body;
  std::string bad = good;
  bad[100] ^= 1;  // signature
  r = Post(site, bad, op);
  EXPECT_EQ(r.status, 400u);
  EXPECT_NE(r.body.find("image signature does not verify"), std::string::npos) << r.body;
  bad = good;
  bad[200000] ^= 1;  // payload
  r = Post(site, bad, op);
  EXPECT_EQ(r.status, 400u);
  EXPECT_NE(r.body.find("payload SHA-256 does not match"), std::string::npos) << r.body;
  r = Post(site, good.substr(0, good.size() - 4096), op);
  EXPECT_EQ(r.status, 400u);
  EXPECT_NE(r.body.find("truncated"), std::string::npos) << r.body;
  std::string body;
  EXPECT_EQ(PostHeaderOnly(site, 160 + 16 * 1024 * 1024 + 1, op, &body), 413u) << body;
  EXPECT_EQ(FilesIn(fw, ".uwbi"), 0u);
  EXPECT_EQ(FilesIn(fw + "/incoming", ""), 0u);
  EXPECT_EQ(site.Get("/v1/firmware", viewer).json["images"].size(), 0u);

  // A good image over REST: 201 with its JSON, then listed and got.
  r = Post(site, good, op);
  ASSERT_EQ(r.status, 201u) << r.body;
  EXPECT_EQ(r.json["id"], 1);
  EXPECT_EQ(r.json["version"], "1.2.3");
  EXPECT_EQ(r.json["hardware_revision"], 1);
  EXPECT_EQ(r.json["security_version"], 5);
  EXPECT_EQ(r.json["payload_size"], payload.size());
  EXPECT_EQ(r.json["size_bytes"], good.size());
  EXPECT_EQ(r.json["signer_key_id"].get<std::string>().size(), 16u);
  EXPECT_NE(r.json["uploaded_by"].get<std::string>().find("token:"), std::string::npos);
  EXPECT_EQ(FilesIn(fw, ".uwbi"), 1u);
  EXPECT_EQ(Post(site, good, op).status, 409u);  // the same file again
  Reply got = site.Get("/v1/firmware/1", viewer);
  EXPECT_EQ(got.status, 200u);
  EXPECT_EQ(got.json["sha256"], r.json["sha256"]);
  EXPECT_EQ(site.Get("/v1/firmware/7", viewer).status, 404u);

  // uwbctl: upload (gRPC stream), list, delete.
  const std::string server = " --server 127.0.0.1:" + std::to_string(site.grpc_port()) + " --token " + op;
  ASSERT_EQ(RunUwbctl("firmware sign --key " + d + "/release --version 2.0.0 " + d + "/app.bin " + d + "/v2.uwbi", &out), 0);
  out.clear();
  ASSERT_EQ(RunUwbctl("firmware upload " + d + "/v2.uwbi" + server, &out), 0) << out;
  EXPECT_NE(out.find("2.0.0"), std::string::npos) << out;
  out.clear();
  EXPECT_EQ(RunUwbctl("firmware upload " + d + "/untrusted.uwbi" + server, &out), 2) << out;
  EXPECT_NE(out.find("not a trusted release key"), std::string::npos) << out;
  out.clear();
  ASSERT_EQ(RunUwbctl("firmware list --json" + server, &out), 0) << out;
  Json list = Json::parse(out, nullptr, false);
  ASSERT_TRUE(list.is_object()) << out;
  ASSERT_EQ(list["images"].size(), 2u);
  EXPECT_EQ(list["images"][1]["version"], "2.0.0");
  out.clear();
  EXPECT_EQ(RunUwbctl("firmware delete 1" + server, &out), 0) << out;
  out.clear();
  EXPECT_EQ(RunUwbctl("firmware delete 1" + server, &out), 6) << out;
  EXPECT_EQ(FilesIn(fw, ".uwbi"), 1u);
  EXPECT_EQ(site.Admin(http::verb::delete_, "/v1/firmware/2").status, 200u);
  EXPECT_EQ(FilesIn(fw, ".uwbi"), 0u);

  // Survives a restart.
  ASSERT_EQ(Post(site, good, op).status, 201u);
  EXPECT_EQ(site.Stop(), 0);
  site.Start();
  list = site.Get("/v1/firmware", viewer).json;
  ASSERT_EQ(list["images"].size(), 1u);
  EXPECT_EQ(list["images"][0]["id"], 3);
}

}  // namespace
}  // namespace uwb::testing
