#include "daemon/app/settings.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "tests/support/status_util.h"

namespace uwb {
namespace {

struct Parsed {
  int rc = -1;
  CommandLine cli;
  std::string out;
  std::string err;
};

Parsed Parse(std::vector<std::string> args) {
  args.insert(args.begin(), "uwbd");
  std::vector<const char*> argv;
  for (const auto& a : args) argv.push_back(a.c_str());
  Parsed p;
  std::ostringstream out, err;
  p.rc = ParseCommandLine(static_cast<int>(argv.size()), argv.data(), &p.cli, out, err);
  p.out = out.str();
  p.err = err.str();
  return p;
}

class TempToml {
 public:
  explicit TempToml(const std::string& text) {
    char tmpl[] = "/tmp/uwbd_settings_XXXXXX";
    const int fd = mkstemp(tmpl);
    EXPECT_GE(fd, 0);
    close(fd);
    path_ = tmpl;
    std::ofstream(path_) << text;
  }
  ~TempToml() { std::remove(path_.c_str()); }
  const std::string& path() const { return path_; }

 private:
  std::string path_;
};

TEST(Settings, DefaultsWithoutArguments) {
  Parsed p = Parse({});
  ASSERT_EQ(p.rc, -1);
  Settings s;
  s.udp_port = 1;
  std::string error;
  ASSERT_TRUE(testing::OkOr(LoadSettings(p.cli, &s), &error)) << error;
  EXPECT_EQ(s, Settings());
  EXPECT_EQ(s.state_dir, "./uwbd-state");
  EXPECT_EQ(s.udp_port, 7710);
  EXPECT_EQ(s.http_port, 8080);
  EXPECT_EQ(s.grpc_port, 50051);
  EXPECT_EQ(s.bind, "127.0.0.1");
  EXPECT_EQ(s.enroll, EnrollMode::kManual);
}

TEST(Settings, PrecedenceDefaultFileFlag) {
  TempToml file("udp_port = 9000\nhttp_port = 9001\nenroll = \"auto\"\n");
  Parsed p = Parse({"--config", file.path(), "--http-port", "9101", "--log-level=debug"});
  ASSERT_EQ(p.rc, -1) << p.err;
  Settings s;
  std::string error;
  ASSERT_TRUE(testing::OkOr(LoadSettings(p.cli, &s), &error)) << error;
  EXPECT_EQ(s.udp_port, 9000);            // file over default
  EXPECT_EQ(s.http_port, 9101);           // flag over file
  EXPECT_EQ(s.enroll, EnrollMode::kAuto); // file
  EXPECT_EQ(s.log_level, "debug");        // flag over default
  EXPECT_EQ(s.grpc_port, 50051);          // default
  EXPECT_EQ(p.cli.flags.size(), 2u);      // only the flags given
}

TEST(Settings, UnknownKeyAndWrongTypeReportFileLineKey) {
  Settings s;
  std::string error;
  EXPECT_FALSE(testing::OkOr(ApplyToml("udp_port = 1\n\nudp_prot = 2\nhttp_port = \"8080\"\n", "site.toml", &s), &error));
  EXPECT_EQ(error,
            "site.toml:3:1: unknown key 'udp_prot'\n"
            "site.toml:4:13: key 'http_port': expected integer, got string");
}

TEST(Settings, BadValuesReportFileLineKey) {
  Settings s;
  std::string error;
  EXPECT_FALSE(testing::OkOr(ApplyToml("udp_port = 70000", "a.toml", &s), &error));
  EXPECT_EQ(error, "a.toml:1:12: key 'udp_port': must be in [0, 65535], got 70000");
  EXPECT_FALSE(testing::OkOr(ApplyToml("enroll = \"sometimes\"", "a.toml", &s), &error));
  EXPECT_EQ(error, "a.toml:1:10: key 'enroll': must be 'manual' or 'auto', got 'sometimes'");
  EXPECT_FALSE(testing::OkOr(ApplyToml("bind = \"localhost\"", "a.toml", &s), &error));
  EXPECT_NE(error.find("a.toml:1:8: key 'bind': not an IPv4 or IPv6 address literal"), std::string::npos);
  EXPECT_FALSE(testing::OkOr(ApplyToml("log_level = \"loud\"", "a.toml", &s), &error));
  EXPECT_NE(error.find("a.toml:1:13: key 'log_level': must be one of"), std::string::npos);
  EXPECT_FALSE(testing::OkOr(ApplyToml("[http]\nport = 1\n", "a.toml", &s), &error));
  EXPECT_EQ(error, "a.toml:1:2: unknown key 'http'");
  EXPECT_FALSE(testing::OkOr(ApplyToml("position_batch_ms = 1.5", "a.toml", &s), &error));
  EXPECT_EQ(error, "a.toml:1:21: key 'position_batch_ms': expected integer, got float");
}

TEST(Settings, SyntaxErrorReportsLine) {
  Settings s;
  std::string error;
  EXPECT_FALSE(testing::OkOr(ApplyToml("udp_port = 1\nhttp_port = = 2\n", "b.toml", &s), &error));
  EXPECT_EQ(error.rfind("b.toml:2:", 0), 0u) << error;
}

TEST(Settings, FlagErrors) {
  Parsed bad_int = Parse({"--udp-port", "many"});
  ASSERT_EQ(bad_int.rc, -1);
  Settings s;
  std::string error;
  EXPECT_FALSE(testing::OkOr(LoadSettings(bad_int.cli, &s), &error));
  EXPECT_EQ(error, "--udp-port: expected an integer, got 'many'");
  Parsed unknown = Parse({"--no-such-flag"});
  EXPECT_NE(unknown.rc, 0);
  EXPECT_NE(unknown.rc, -1);
  CommandLine missing;
  missing.config_file = "/nonexistent/uwbd.toml";
  EXPECT_FALSE(testing::OkOr(LoadSettings(missing, &s), &error));
  EXPECT_EQ(error, "/nonexistent/uwbd.toml: cannot open config file");
}

TEST(Settings, HelpDocumentsEveryFlag) {
  Parsed p = Parse({"--help"});
  EXPECT_EQ(p.rc, 0);
  for (const char* flag : {"--config", "--print-config", "--state-dir", "--udp-port", "--http-port", "--grpc-port",
                           "--bind", "--enroll", "--survey", "--log-level", "--position-history-retention-days",
                           "--position-batch-ms", "--web-root", "--new-gateway-key"}) {
    EXPECT_NE(p.out.find(flag), std::string::npos) << flag;
  }
  EXPECT_NE(p.out.find("7710"), std::string::npos);  // defaults shown
}

TEST(Settings, NewGatewayKeyIsAOneOffFlagNotASetting) {
  EXPECT_FALSE(Parse({}).cli.new_gateway_key);
  Parsed p = Parse({"--new-gateway-key"});
  EXPECT_EQ(p.rc, -1) << p.err;
  EXPECT_TRUE(p.cli.new_gateway_key);
  EXPECT_TRUE(p.cli.flags.empty());
  std::string error;
  Settings s;
  EXPECT_FALSE(testing::OkOr(ApplyToml("new_gateway_key = \"yes\"\n", "f.toml", &s), &error));
  EXPECT_NE(error.find("unknown key 'new_gateway_key'"), std::string::npos) << error;
}

TEST(Settings, PrintedConfigParsesBackToTheSameSettings) {
  Settings s;
  s.state_dir = "/var/lib/uwbd \"quoted\"\\";
  s.bind = "::1";
  s.udp_port = 1;
  s.enroll = EnrollMode::kAuto;
  s.web_root = "/srv/www";
  s.position_batch_ms = 17;
  const std::string text = SettingsToToml(s);
  Settings back;
  std::string error;
  ASSERT_TRUE(testing::OkOr(ApplyToml(text, "printed", &back), &error)) << error << "\n" << text;
  EXPECT_EQ(back, s);
  EXPECT_NE(text.find("\nudp_port = 1\n"), std::string::npos);
  EXPECT_NE(text.find("\nenroll = \"auto\"\n"), std::string::npos);
}

TEST(Settings, ApiBindAndHttpLimits) {
  TempToml t("bind = \"0.0.0.0\"\napi_bind = \"127.0.0.1\"\nhttp_max_connections = 100\n"
             "http_max_connections_per_source = 4\nhttp_header_timeout_ms = 2500\n");
  CommandLine cli;
  cli.config_file = t.path();
  Settings s;
  std::string error;
  ASSERT_TRUE(testing::OkOr(LoadSettings(cli, &s), &error)) << error;
  EXPECT_EQ(ApiBindAddress(s), "127.0.0.1");
  EXPECT_EQ(s.http_max_connections, 100u);
  EXPECT_EQ(s.http_max_connections_per_source, 4u);
  EXPECT_EQ(s.http_header_timeout_ms, 2500u);
  s.api_bind.clear();
  EXPECT_EQ(ApiBindAddress(s), "0.0.0.0");  // empty: the API follows bind
  TempToml bad("api_bind = \"localhost\"\nhttp_header_timeout_ms = 0\n");
  cli.config_file = bad.path();
  EXPECT_FALSE(testing::OkOr(LoadSettings(cli, &s), &error));
  EXPECT_NE(error.find("api_bind"), std::string::npos) << error;
  EXPECT_NE(error.find("http_header_timeout_ms"), std::string::npos) << error;

  for (const char* a : {"127.0.0.1", "127.1.2.3", "::1", "::ffff:127.0.0.1"}) EXPECT_TRUE(IsLoopbackAddress(a)) << a;
  for (const char* a : {"0.0.0.0", "::", "192.0.2.1", "::ffff:192.0.2.1", "localhost", ""}) {
    EXPECT_FALSE(IsLoopbackAddress(a)) << a;
  }
}

TEST(Settings, DiffAndLiveApply) {
  Settings a;
  Settings b = a;
  b.log_level = "debug";
  b.udp_port = 9999;
  b.position_batch_ms = 1000;
  const auto changes = DiffSettings(a, b);
  ASSERT_EQ(changes.size(), 3u);
  EXPECT_EQ(changes[0].key, "udp_port");
  EXPECT_FALSE(changes[0].live);
  EXPECT_EQ(changes[0].old_value, "7710");
  EXPECT_EQ(changes[0].new_value, "9999");
  EXPECT_EQ(changes[1].key, "log_level");
  EXPECT_TRUE(changes[1].live);
  EXPECT_EQ(changes[1].new_value, "\"debug\"");
  EXPECT_EQ(changes[2].key, "position_batch_ms");
  const Settings applied = ApplyLiveSettings(a, b);
  EXPECT_EQ(applied.log_level, "debug");
  EXPECT_EQ(applied.position_batch_ms, 1000u);
  EXPECT_EQ(applied.udp_port, 7710);  // needs a restart
  EXPECT_TRUE(DiffSettings(a, a).empty());
}

}  // namespace
}  // namespace uwb
