// Process-level tests: the real `uwbd` binary with a temporary state dir, free ports, a fake
// NOTIFY_SOCKET, real HTTP requests and real signals.
#include <gtest/gtest.h>

#include "tests/support/sqlite_util.h"
#include <signal.h>
#include <sqlite3.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "daemon/http/http_test_client.h"
#include "tests/support/process_util.h"

#ifndef UWBD_BINARY
#error "UWBD_BINARY must name the uwbd executable"
#endif

namespace uwb {
namespace {

using Clock = std::chrono::steady_clock;
using testing::FreePort;
// Generous: the sanitizer build on a loaded 2-core machine starts slowly. The 2 s stop limit is not
// relaxed.
constexpr auto kStartTimeout = std::chrono::seconds(20);

std::string ReadFile(const std::string& p) {
  std::ifstream in(p);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

unsigned Mode(const std::string& p) {
  struct stat st {};
  EXPECT_EQ(::stat(p.c_str(), &st), 0) << p;
  return st.st_mode & 0777;
}

// A unix datagram socket standing in for systemd's notification socket.
class FakeNotifySocket {
 public:
  explicit FakeNotifySocket(std::string path) : path_(std::move(path)) {
    fd_ = ::socket(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC, 0);
    sockaddr_un a{};
    a.sun_family = AF_UNIX;
    std::snprintf(a.sun_path, sizeof(a.sun_path), "%s", path_.c_str());
    EXPECT_EQ(::bind(fd_, reinterpret_cast<sockaddr*>(&a), sizeof(a)), 0) << path_;
  }
  ~FakeNotifySocket() {
    ::close(fd_);
    ::unlink(path_.c_str());
  }
  const std::string& path() const { return path_; }
  // Waits for a datagram containing `needle`; every datagram received is kept in messages().
  bool WaitFor(const std::string& needle, std::chrono::milliseconds timeout) {
    for (const auto& m : messages_) {
      if (m.find(needle) != std::string::npos) return true;
    }
    const auto deadline = Clock::now() + timeout;
    while (Clock::now() < deadline) {
      pollfd p{fd_, POLLIN, 0};
      const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now());
      if (::poll(&p, 1, static_cast<int>(std::max<int64_t>(left.count(), 1))) <= 0) continue;
      char buf[4096];
      const ssize_t n = ::recv(fd_, buf, sizeof(buf), 0);
      if (n <= 0) continue;
      messages_.emplace_back(buf, static_cast<size_t>(n));
      if (messages_.back().find(needle) != std::string::npos) return true;
    }
    return false;
  }
  const std::vector<std::string>& messages() const { return messages_; }

 private:
  std::string path_;
  int fd_ = -1;
  std::vector<std::string> messages_;
};

// A running uwbd with stdout+stderr captured.
class UwbdProcess : public testing::ChildProcess {
 public:
  UwbdProcess(const std::vector<std::string>& args, const std::map<std::string, std::string>& env)
      : ChildProcess(UWBD_BINARY, args, env) {}
};

class UwbdProcessTest : public ::testing::Test {
 protected:
  void SetUp() override {
    char tmpl[] = "/tmp/uwbd_proc_XXXXXX";
    ASSERT_NE(::mkdtemp(tmpl), nullptr);
    root_ = tmpl;
    state_dir_ = root_ + "/state";
    http_port_ = FreePort(SOCK_STREAM);
    config_ = root_ + "/uwbd.toml";
    WriteConfig("info", http_port_);
  }
  void TearDown() override { std::filesystem::remove_all(root_); }

  void WriteConfig(const std::string& level, uint16_t http_port) {
    std::ofstream(config_) << "# test config\nlog_level = \"" << level << "\"\nhttp_port = " << http_port
                           << "\nudp_port = " << FreePort(SOCK_DGRAM) << "\ngrpc_port = " << FreePort(SOCK_STREAM)
                           << "\n";
  }
  std::vector<std::string> Args() const { return {"--config", config_, "--state-dir", state_dir_}; }

  bool WaitHealthy(std::chrono::milliseconds timeout) {
    const auto deadline = Clock::now() + timeout;
    while (Clock::now() < deadline) {
      try {
        auto res = testing::HttpGet("127.0.0.1", http_port_, "/healthz");
        if (res.result() == boost::beast::http::status::ok) return true;
      } catch (const std::exception&) {
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    return false;
  }

  std::string root_, state_dir_, config_;
  uint16_t http_port_ = 0;
};

TEST_F(UwbdProcessTest, StartsNotifiesReloadsAndStopsWithin2s) {
  FakeNotifySocket notify(root_ + "/notify.sock");
  UwbdProcess uwbd(Args(), {{"NOTIFY_SOCKET", notify.path()}, {"WATCHDOG_USEC", "200000"},
                            {"JOURNAL_STREAM", "8:12345"}});
  ASSERT_TRUE(notify.WaitFor("READY=1", kStartTimeout)) << uwbd.output();
  // Listeners are up when READY=1 is sent: no retry needed.
  auto health = testing::HttpGet("127.0.0.1", http_port_, "/healthz");
  EXPECT_EQ(health.result(), boost::beast::http::status::ok);
  EXPECT_EQ(health.body(), "{\"status\":\"ok\"}");
  auto metrics = testing::HttpGet("127.0.0.1", http_port_, "/metrics");
  EXPECT_EQ(metrics.result(), boost::beast::http::status::ok);
  EXPECT_NE(metrics.body().find("# TYPE uwbd_uptime_seconds gauge\n"), std::string::npos) << metrics.body();
  EXPECT_NE(metrics.body().find("\nuwbd_ready 1\n"), std::string::npos);
  EXPECT_NE(metrics.body().find("uwbd_build_info{version=\""), std::string::npos);
  EXPECT_EQ(testing::HttpGet("127.0.0.1", http_port_, "/nope").result(), boost::beast::http::status::not_found);

  // State dir, key pair and public key.
  EXPECT_EQ(Mode(state_dir_), 0700u);
  EXPECT_EQ(Mode(state_dir_ + "/gateway.key"), 0600u);
  const std::string pub = ReadFile(state_dir_ + "/gateway.pub");
  EXPECT_EQ(pub.size(), 65u);
  EXPECT_EQ(pub.find_first_not_of("0123456789abcdef"), 64u);

  // Watchdog pings at half of WATCHDOG_USEC.
  EXPECT_TRUE(notify.WaitFor("WATCHDOG=1", std::chrono::seconds(5)));

  // Journald form: priority prefix, no timestamp.
  ASSERT_TRUE(uwbd.WaitForOutput("ready in", std::chrono::seconds(5)));
  EXPECT_EQ(uwbd.output().rfind("<6>uwbd ", 0), 0u) << uwbd.output();

  // SIGHUP: a live change is applied, a restart-only change is reported and not applied.
  const uint16_t other_port = FreePort(SOCK_STREAM);
  WriteConfig("debug", other_port);
  uwbd.Signal(SIGHUP);
  EXPECT_TRUE(uwbd.WaitForOutput("reload done", std::chrono::seconds(10))) << uwbd.output();
  EXPECT_NE(uwbd.output().find("reload: log_level changed \"info\" -> \"debug\""), std::string::npos)
      << uwbd.output();
  EXPECT_NE(uwbd.output().find("<4>reload: http_port changed " + std::to_string(http_port_) + " -> " +
                               std::to_string(other_port) + " (needs a restart"),
            std::string::npos)
      << uwbd.output();
  EXPECT_TRUE(notify.WaitFor("RELOADING=1", std::chrono::seconds(5)));
  EXPECT_EQ(testing::HttpGet("127.0.0.1", http_port_, "/healthz").result(), boost::beast::http::status::ok);
  metrics = testing::HttpGet("127.0.0.1", http_port_, "/metrics");
  EXPECT_NE(metrics.body().find("uwbd_config_reloads_total{result=\"ok\"} 1\n"), std::string::npos);

  // A broken file at reload keeps the running configuration.
  std::ofstream(config_) << "log_level = 3\n";
  uwbd.Signal(SIGHUP);
  EXPECT_TRUE(uwbd.WaitForOutput("reload failed", std::chrono::seconds(10))) << uwbd.output();
  EXPECT_NE(uwbd.output().find(config_ + ":1:13: key 'log_level': expected string, got integer"), std::string::npos)
      << uwbd.output();
  EXPECT_EQ(testing::HttpGet("127.0.0.1", http_port_, "/healthz").result(), boost::beast::http::status::ok);

  // An idle keep-alive client must not hold up the stop.
  testing::TestHttpConnection idle("127.0.0.1", http_port_);
  EXPECT_EQ(idle.Request(boost::beast::http::verb::get, "/healthz").result(), boost::beast::http::status::ok);

  const auto t0 = Clock::now();
  uwbd.Signal(SIGTERM);
  const int code = uwbd.WaitExit(std::chrono::seconds(2));
  const auto took = Clock::now() - t0;
  EXPECT_EQ(code, 0) << uwbd.output();
  EXPECT_LT(took, std::chrono::seconds(2));
  EXPECT_TRUE(notify.WaitFor("STOPPING=1", std::chrono::seconds(1)));
  EXPECT_NE(uwbd.output().find("stopped in"), std::string::npos) << uwbd.output();
  EXPECT_TRUE(idle.ServerClosed());
}

TEST_F(UwbdProcessTest, RestartKeepsKeyAndSigintStops) {
  std::string first_pub;
  for (int run = 0; run < 2; ++run) {
    UwbdProcess uwbd(Args(), {});
    ASSERT_TRUE(WaitHealthy(kStartTimeout)) << uwbd.output();
    const std::string pub = ReadFile(state_dir_ + "/gateway.pub");
    if (run == 0) {
      first_pub = pub;
      EXPECT_TRUE(uwbd.WaitForOutput("(created)", std::chrono::seconds(5))) << uwbd.output();
    } else {
      EXPECT_EQ(pub, first_pub);
      EXPECT_TRUE(uwbd.WaitForOutput("(loaded)", std::chrono::seconds(5))) << uwbd.output();
    }
    // Not under journald: lines carry a timestamp after the priority.
    ASSERT_TRUE(uwbd.WaitForOutput("ready in", std::chrono::seconds(5))) << uwbd.output();
    EXPECT_EQ(uwbd.output().rfind("<6>20", 0), 0u) << uwbd.output();
    uwbd.Signal(run == 0 ? SIGTERM : SIGINT);
    EXPECT_EQ(uwbd.WaitExit(std::chrono::seconds(2)), 0) << uwbd.output();
  }
}

TEST_F(UwbdProcessTest, BusyHttpPortFailsStartUpWithExit1) {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  a.sin_port = htons(http_port_);
  ASSERT_EQ(::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof(a)), 0);
  ASSERT_EQ(::listen(fd, 1), 0);
  UwbdProcess uwbd(Args(), {});
  EXPECT_EQ(uwbd.WaitExit(kStartTimeout), 1) << uwbd.output();
  EXPECT_NE(uwbd.output().find("start-up failed: http: bind 127.0.0.1:" + std::to_string(http_port_)),
            std::string::npos)
      << uwbd.output();
  ::close(fd);
}

TEST_F(UwbdProcessTest, MissingGatewayKeyWithApprovedBoardsRefusesToStartUnlessNewKeyIsAsked) {
  {
    UwbdProcess first(Args(), {});
    ASSERT_TRUE(WaitHealthy(kStartTimeout)) << first.output();
    first.Signal(SIGTERM);
    ASSERT_EQ(first.WaitExit(std::chrono::seconds(2)), 0) << first.output();
  }
  const std::string old_pub = ReadFile(state_dir_ + "/gateway.pub");
  uwb::testing::RawSql(state_dir_ + "/uwbd.db",
      "INSERT INTO devices(device_id, role, public_key, state, short_address, created_at_ms)"
      " VALUES(42, 'tag', zeroblob(32), 'approved', 1, 10)");
  ASSERT_TRUE(std::filesystem::remove(state_dir_ + "/gateway.key"));
  {
    UwbdProcess refused(Args(), {});
    EXPECT_EQ(refused.WaitExit(kStartTimeout), 1) << refused.output();
    EXPECT_NE(refused.output().find("start-up failed: " + state_dir_ + "/gateway.key is missing, but the database "
                                    "lists 1 approved board"),
              std::string::npos)
        << refused.output();
    EXPECT_NE(refused.output().find("Restore " + state_dir_ + "/gateway.key from a backup"), std::string::npos);
    EXPECT_NE(refused.output().find("--new-gateway-key"), std::string::npos);
    EXPECT_FALSE(std::filesystem::exists(state_dir_ + "/gateway.key"));
    EXPECT_EQ(ReadFile(state_dir_ + "/gateway.pub"), old_pub);
  }
  std::vector<std::string> args = Args();
  args.push_back("--new-gateway-key");
  {
    UwbdProcess renewed(args, {});
    ASSERT_TRUE(WaitHealthy(kStartTimeout)) << renewed.output();
    EXPECT_NE(renewed.output().find("<4>"), std::string::npos);
    EXPECT_NE(renewed.output().find("--new-gateway-key: " + state_dir_ + "/gateway.key was missing; creating a new "
                                    "key. 1 approved board holds the old public key"),
              std::string::npos)
        << renewed.output();
    EXPECT_NE(renewed.output().find("(created)"), std::string::npos);
    EXPECT_NE(ReadFile(state_dir_ + "/gateway.pub"), old_pub);
    renewed.Signal(SIGTERM);
    EXPECT_EQ(renewed.WaitExit(std::chrono::seconds(2)), 0) << renewed.output();
  }
  // A key readable by others is loaded with a warning.
  ASSERT_EQ(::chmod((state_dir_ + "/gateway.key").c_str(), 0644), 0);
  UwbdProcess loose(Args(), {});
  ASSERT_TRUE(WaitHealthy(kStartTimeout)) << loose.output();
  EXPECT_NE(loose.output().find(state_dir_ + "/gateway.key: the gateway's secret key is accessible to group/others "
                                "(mode 644)"),
            std::string::npos)
      << loose.output();
  loose.Signal(SIGTERM);
  EXPECT_EQ(loose.WaitExit(std::chrono::seconds(2)), 0) << loose.output();
}

// A corrupt database stops start-up with a clear error, and uwbd writes nothing to it first.
TEST_F(UwbdProcessTest, CorruptDatabaseStopsStartUpBeforeAnyWrite) {
  {
    UwbdProcess first(Args(), {});
    ASSERT_TRUE(WaitHealthy(kStartTimeout)) << first.output();
    first.Signal(SIGTERM);
    ASSERT_EQ(first.WaitExit(std::chrono::seconds(2)), 0) << first.output();
  }
  const std::string db = state_dir_ + "/uwbd.db";
  ASSERT_FALSE(std::filesystem::exists(db + "-wal"));
  std::string bytes = uwb::testing::FileBytes(db);
  const size_t pages = bytes.size() / 4096;
  ASSERT_GT(pages, 4u);
  const size_t page = pages / 2;  // every page of a fresh store is in use (no free list)
  for (size_t i = page * 4096; i < (page + 1) * 4096; ++i) bytes[i] = static_cast<char>(0xA5);
  { std::ofstream(db, std::ios::binary | std::ios::trunc) << bytes; }
  UwbdProcess uwbd(Args(), {});
  EXPECT_EQ(uwbd.WaitExit(kStartTimeout), 1) << uwbd.output();
  EXPECT_NE(uwbd.output().find("start-up failed: gateway: "), std::string::npos) << uwbd.output();
  // Which check finds it depends on what the page holds: the integrity check ("database D is
  // corrupt (integrity check: ...)") or, for a page of the schema table, the first read ("open
  // database D: ... the file is corrupt or not a database and was not modified").
  const std::string out = uwbd.output();
  EXPECT_TRUE(out.find("database " + db + " is corrupt") != std::string::npos ||
              out.find("open database " + db + ": database disk image is malformed") != std::string::npos)
      << out;
  EXPECT_NE(out.find("not modified"), std::string::npos) << out;
  EXPECT_EQ(uwb::testing::FileBytes(db), bytes);
  EXPECT_FALSE(std::filesystem::exists(db + "-wal"));
  EXPECT_FALSE(std::filesystem::exists(db + "-shm"));
}

TEST_F(UwbdProcessTest, BadConfigExits2WithFileLineKey) {
  std::ofstream(config_) << "udp_port = 1\nweb_rot = \"/srv\"\n";
  UwbdProcess uwbd(Args(), {});
  EXPECT_EQ(uwbd.WaitExit(kStartTimeout), 2);
  EXPECT_NE(uwbd.output().find(config_ + ":2:1: unknown key 'web_rot'"), std::string::npos) << uwbd.output();
  EXPECT_FALSE(std::filesystem::exists(state_dir_));  // nothing created for a bad config
}

TEST_F(UwbdProcessTest, PrintConfigShowsEffectiveSettings) {
  std::vector<std::string> args = Args();
  args.insert(args.end(), {"--print-config", "--enroll", "auto"});
  UwbdProcess uwbd(args, {});
  EXPECT_EQ(uwbd.WaitExit(kStartTimeout), 0);
  EXPECT_NE(uwbd.output().find("\nhttp_port = " + std::to_string(http_port_) + "\n"), std::string::npos)
      << uwbd.output();
  EXPECT_NE(uwbd.output().find("\nenroll = \"auto\"\n"), std::string::npos);
  EXPECT_NE(uwbd.output().find("\nstate_dir = \"" + state_dir_ + "\"\n"), std::string::npos);
  EXPECT_NE(uwbd.output().find("\nlog_level = \"info\"\n"), std::string::npos);
}

}  // namespace
}  // namespace uwb
