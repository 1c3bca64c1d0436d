// deploy/uwbd.service must pass `systemd-analyze verify` and rate an exposure <= 2.0 in
// `systemd-analyze security --offline=true`; deploy/uwbd.toml must be a valid uwbd config.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "daemon/app/settings.h"
#include "tests/support/status_util.h"

#ifndef UWB_SOURCE_DIR
#error "UWB_SOURCE_DIR must name the source tree"
#endif
#ifndef UWBD_BINARY
#error "UWBD_BINARY must name the uwbd executable"
#endif

namespace uwb {
namespace {

std::string ReadFile(const std::string& p) {
  std::ifstream in(p);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

// Runs a shell command; returns its exit code and combined output.
int RunCommand(const std::string& cmd, std::string* output) {
  FILE* f = ::popen((cmd + " 2>&1").c_str(), "r");
  if (f == nullptr) return -1;
  char buf[4096];
  size_t n;
  output->clear();
  while ((n = std::fread(buf, 1, sizeof(buf), f)) > 0) output->append(buf, n);
  const int status = ::pclose(f);
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

bool HaveSystemdAnalyze() {
  std::string out;
  return RunCommand("command -v systemd-analyze", &out) == 0;
}

class ServiceUnitTest : public ::testing::Test {
 protected:
  void SetUp() override {
    unit_ = ReadFile(std::string(UWB_SOURCE_DIR) + "/deploy/uwbd.service");
    ASSERT_FALSE(unit_.empty());
    char tmpl[] = "/tmp/uwbd_unit_XXXXXX";
    ASSERT_NE(::mkdtemp(tmpl), nullptr);
    dir_ = tmpl;
    // verify needs ExecStart's binary to exist: point it at the built one.
    std::string copy = unit_;
    const std::string from = "ExecStart=/usr/bin/uwbd ";
    const size_t at = copy.find(from);
    ASSERT_NE(at, std::string::npos);
    copy.replace(at, from.size(), std::string("ExecStart=") + UWBD_BINARY + " ");
    path_ = dir_ + "/uwbd.service";
    std::ofstream(path_) << copy;
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }

  std::string unit_, dir_, path_;
};

TEST_F(ServiceUnitTest, DeclaresTheServiceContract) {
  for (const char* line : {"\nType=notify\n", "\nExecStart=/usr/bin/uwbd --state-dir /var/lib/uwbd --config "
                           "/etc/uwbd/uwbd.toml\n", "\nExecReload=/bin/kill -HUP $MAINPID\n", "\nDynamicUser=yes\n",
                           "\nStateDirectory=uwbd\n", "\nProtectSystem=strict\n", "\nUMask=0077\n",
                           "\nRestrictAddressFamilies=AF_INET AF_INET6 AF_UNIX\n",
                           "\nSystemCallFilter=@system-service\n", "\nCapabilityBoundingSet=\n"}) {
    EXPECT_NE(unit_.find(line), std::string::npos) << line;
  }
  EXPECT_NE(unit_.find("\nWatchdogSec="), std::string::npos);
  // Boards must stay reachable: no blanket IP deny.
  EXPECT_EQ(unit_.find("\nIPAddressDeny=any"), std::string::npos);
}

TEST_F(ServiceUnitTest, SystemdAnalyzeVerifyAccepts) {
  if (!HaveSystemdAnalyze()) GTEST_SKIP() << "systemd-analyze not installed";
  std::string out;
  const int rc = RunCommand("systemd-analyze verify " + path_, &out);
  EXPECT_EQ(rc, 0) << out;
  EXPECT_EQ(out.find("uwbd.service:"), std::string::npos) << out;  // no warning about our unit
}

TEST_F(ServiceUnitTest, SecurityExposureAtMost2) {
  if (!HaveSystemdAnalyze()) GTEST_SKIP() << "systemd-analyze not installed";
  std::string out;
  RunCommand("systemd-analyze security --offline=true --no-pager " + path_, &out);
  // "→ Overall exposure level for uwbd.service: 1.2 OK 🙂" (std::regex trips a GCC 12 -Werror
  // false positive in the sanitizer build, hence plain string search).
  const std::string marker = "Overall exposure level for uwbd.service: ";
  const size_t at = out.find(marker);
  ASSERT_NE(at, std::string::npos) << out;
  size_t digits = 0;
  const double exposure = std::stod(out.substr(at + marker.size()), &digits);
  ASSERT_GT(digits, 0u) << out;
  std::printf("systemd-analyze security exposure: %.1f\n", exposure);
  EXPECT_LE(exposure, 2.0) << out;
}

TEST(ShippedConfig, ParsesAndMatchesDefaultsExceptBindAndWebRoot) {
  CommandLine cli;
  cli.config_file = std::string(UWB_SOURCE_DIR) + "/deploy/uwbd.toml";
  Settings s;
  std::string error;
  ASSERT_TRUE(testing::OkOr(LoadSettings(cli, &s), &error)) << error;
  Settings expected;
  expected.bind = "0.0.0.0";                  // a real site must be reachable by its boards
  expected.api_bind = "127.0.0.1";            // the API stays on loopback until TLS is set up
  expected.web_root = "/usr/share/uwb-rtls/web";  // where `cmake --install --component web` puts it
  EXPECT_EQ(s, expected) << SettingsToToml(s);
}

}  // namespace
}  // namespace uwb
