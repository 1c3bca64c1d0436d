// `uwbctl provision`'s conversation against the firmware's own console (HandleProvisioningLine) at
// the far end of a pseudo-terminal: the tool opens the pty's slave like a USB UART, a thread plays
// the board on the master (boot chatter, one reply line per command, save and reboot actions).
#include "sdk/uwbctl/provision/provision_flow.h"

#include <fcntl.h>
#include <gtest/gtest.h>
#include <poll.h>
#include <pty.h>
#include <unistd.h>

#include <atomic>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>
#include <thread>

#include "firmware/app/provisioning.h"

namespace uwb {
namespace {

// The board: the firmware's console on the master side of a pty.
class FakeBoard {
 public:
  FakeBoard() {
    char name[128] = {};
    if (::openpty(&master_, &slave_, name, nullptr, nullptr) != 0) return;
    slave_path_ = name;
    thread_ = std::thread([this] { Loop(); });
  }
  ~FakeBoard() {
    stop_ = true;
    if (thread_.joinable()) thread_.join();
    if (slave_ >= 0) ::close(slave_);
    if (master_ >= 0) ::close(master_);
  }
  const std::string& port() const { return slave_path_; }
  ProvisioningRecord saved() const { return saved_; }
  int saves() const { return saves_; }
  int reboots() const { return reboots_; }
  bool silent = false;  // a board that never answers (wrong port, wrong baud rate)

 private:
  void Write(const std::string& s) {
    const std::string out = s + "\r\n";
    ssize_t n = ::write(master_, out.data(), out.size());
    (void)n;
  }
  void Loop() {
    Write("I (312) boot: uwb-rtls console ready");  // chatter the tool must skip
    std::string line;
    while (!stop_) {
      pollfd p{master_, POLLIN, 0};
      if (::poll(&p, 1, 20) <= 0) continue;
      char c;
      if (::read(master_, &c, 1) != 1) continue;
      if (c == '\r') continue;
      if (c != '\n') {
        line.push_back(c);
        continue;
      }
      if (!silent) {
        const ConsoleReply r = HandleProvisioningLine(line.data(), line.size(), &ram_);
        if (r.action == ConsoleAction::kSave) {
          saved_ = ram_;
          ++saves_;
        }
        if (r.action == ConsoleAction::kReboot) ++reboots_;
        Write(r.text.data());
        if (r.action == ConsoleAction::kReboot) ram_ = saved_;  // the board restarts from its stored record
      }
      line.clear();
    }
  }

  int master_ = -1, slave_ = -1;
  std::string slave_path_;
  std::thread thread_;
  std::atomic<bool> stop_{false};
  ProvisioningRecord ram_{}, saved_{};
  std::atomic<int> saves_{0}, reboots_{0};
};

std::string KeyFile(const std::string& hex) {
  const auto path = std::filesystem::temp_directory_path() / ("uwb-provision-test-" + std::to_string(::getpid()) + ".pub");
  std::ofstream(path) << hex << "\n";
  return path.string();
}

TEST(UwbctlProvision, SetsSavesAndRebootsABoardOverItsSerialConsole) {
  FakeBoard board;
  ASSERT_FALSE(board.port().empty()) << "openpty";
  Result<SerialConsole> console = SerialConsole::Open(board.port());
  ASSERT_TRUE(console.ok()) << console.status().message();
  const std::string key(64, 'a');
  const Result<std::string> key_hex = ReadGatewayKeyFile(KeyFile(key));
  ASSERT_TRUE(key_hex.ok()) << key_hex.status().message();

  ProvisionRequest r;
  r.role = "tag";
  r.device_id = "deca000000000abc";
  r.pan = 0xCAFE;
  r.antenna_delay = std::make_pair(16390u, 16380u);
  r.gateway = "192.168.1.10:7000";
  r.gateway_key_hex = *key_hex;
  r.wifi_ssid = "warehouse";
  r.wifi_password = "s3cret";
  const Result<ProvisionOutcome> out = RunProvisioning(*console, r);
  ASSERT_TRUE(out.ok()) << out.status().message();

  EXPECT_EQ(board.saves(), 1);
  EXPECT_EQ(board.reboots(), 1);
  const ProvisioningRecord saved = board.saved();
  EXPECT_EQ(saved.board.device_id, 0xdeca000000000abcull);
  EXPECT_FALSE(saved.board.is_anchor);
  EXPECT_EQ(saved.board.pan, 0xCAFE);
  EXPECT_EQ(saved.board.tx_antenna_delay_ticks, 16390);
  EXPECT_EQ(saved.board.rx_antenna_delay_ticks, 16380);
  EXPECT_STREQ(saved.wifi_ssid.data(), "warehouse");
  EXPECT_STREQ(saved.wifi_password.data(), "s3cret");
  EXPECT_NE(out->after.find("role=tag"), std::string::npos) << out->after;
  EXPECT_NE(out->after.find("wifi_password=set"), std::string::npos) << out->after;
  EXPECT_EQ(out->before.find("wifi_password=set"), std::string::npos) << out->before;
  for (const std::string& c : out->sent) EXPECT_EQ(c.find("s3cret"), std::string::npos) << "password masked: " << c;
  EXPECT_FALSE(console->skipped().empty()) << "the boot line was skipped, not taken for a reply";
}

TEST(UwbctlProvision, ARefusedCommandIsNamedAndNothingIsSaved) {
  FakeBoard board;
  ASSERT_FALSE(board.port().empty());
  Result<SerialConsole> console = SerialConsole::Open(board.port());
  ASSERT_TRUE(console.ok());
  ProvisionRequest r;
  r.role = "tag";
  r.gateway = "999.1.1.1:7000";  // the board refuses it
  const Result<ProvisionOutcome> out = RunProvisioning(*console, r);
  ASSERT_FALSE(out.ok());
  EXPECT_EQ(out.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(std::string(out.status().message()).find("set gateway 999.1.1.1:7000"), std::string::npos) << out.status().message();
  EXPECT_NE(std::string(out.status().message()).find("nothing saved"), std::string::npos);
  EXPECT_EQ(board.saves(), 0);
  EXPECT_EQ(board.reboots(), 0);
}

TEST(UwbctlProvision, ASilentBoardTimesOutAndBadKeyFilesAreRefused) {
  FakeBoard board;
  board.silent = true;
  ASSERT_FALSE(board.port().empty());
  Result<SerialConsole> console = SerialConsole::Open(board.port());
  ASSERT_TRUE(console.ok());
  ProvisionRequest r;
  r.timeout = std::chrono::milliseconds(200);
  const Result<ProvisionOutcome> out = RunProvisioning(*console, r);
  ASSERT_FALSE(out.ok());
  EXPECT_EQ(out.status().code(), StatusCode::kUnavailable);
  EXPECT_NE(std::string(out.status().message()).find("no reply"), std::string::npos) << out.status().message();

  EXPECT_FALSE(ReadGatewayKeyFile(KeyFile("abc")).ok());
  EXPECT_FALSE(ReadGatewayKeyFile(KeyFile(std::string(63, 'a') + "g")).ok());
  EXPECT_FALSE(ReadGatewayKeyFile("/nonexistent/gateway.pub").ok());
  EXPECT_FALSE(SerialConsole::Open("/nonexistent/ttyUSB9").ok());
}

}  // namespace
}  // namespace uwb
