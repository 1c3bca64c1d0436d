// `uwbctl provision`'s conversation against the firmware's own console (HandleProvisioningLine) at
// the far end of a pseudo-terminal: the tool opens the pty's slave like a USB UART, a thread plays
// the board on the master (boot chatter, one reply line per command, save and reboot actions).
#include "sdk/uwbctl/provision/provision_flow.h"

#include <fcntl.h>
#include <gtest/gtest.h>
#include <poll.h>
#include <pty.h>
#include <termios.h>
#include <unistd.h>

#include <atomic>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>
#include <mutex>
#include <thread>
#include <vector>

#include "core/ota/firmware_image.h"
#include "core/protocol/protocol_init.h"
#include "firmware/app/provisioning.h"

namespace uwb {
namespace {

// The board: the firmware's console on the master side of a pty.
class FakeBoard {
 public:
  explicit FakeBoard(const PublicKey& board_key = PublicKey{}) : board_key_(board_key) {
    char name[128] = {};
    // Raw from the start, like a UART: a cooked pty would echo the board's boot line back to it
    // before the tool has opened (and switched) the port.
    termios raw{};
    ::cfmakeraw(&raw);
    if (::openpty(&master_, &slave_, name, &raw, nullptr) != 0) return;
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
  std::atomic<bool> silent{false};           // never answers (wrong port, wrong baud rate)
  std::atomic<bool> corrupt_replies{false};  // flips a bit of every reply after its check was computed
  std::vector<std::string> received() const {
    std::lock_guard<std::mutex> lock(mu_);
    return received_;
  }

 private:
  void Write(const std::string& s) {
    const std::string out = s + "\r\n";
    ssize_t n = ::write(master_, out.data(), out.size());
    (void)n;
  }
  void Loop() {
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
        {
          std::lock_guard<std::mutex> lock(mu_);
          received_.push_back(line);
        }
        // Log chatter the tool must skip, between its first command and the reply (chatter written
        // before the tool opened the port may be flushed by its Open()).
        if (received_.size() == 1) Write("I (312) uwb: console ready");
        console_.board_key = &board_key_;
        const ConsoleReply r = HandleProvisioningLine(line.data(), line.size(), &console_);
        if (r.action == ConsoleAction::kSave) {
          saved_ = console_.staged;
          CommitSaved(&console_);
          ++saves_;
        }
        if (r.action == ConsoleAction::kReboot) ++reboots_;
        std::string text = r.text.data();
        if (corrupt_replies && !text.empty()) text.back() = text.back() == '0' ? '1' : '0';  // damaged on the wire
        Write(text);
        if (r.action == ConsoleAction::kReboot) console_ = MakeProvisioningConsole(saved_);  // restarts from its stored record
      }
      line.clear();
    }
  }

  const PublicKey board_key_;  // the identity key the board's show reports
  ProvisioningConsole console_ = MakeProvisioningConsole(ProvisioningRecord{});
  mutable std::mutex mu_;
  std::vector<std::string> received_;
  int master_ = -1, slave_ = -1;
  std::string slave_path_;
  std::thread thread_;
  std::atomic<bool> stop_{false};
  ProvisioningRecord saved_{};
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

std::string HexOf(const uint8_t* p, size_t n) {
  std::string s;
  char b[3];
  for (size_t i = 0; i < n; ++i) {
    std::snprintf(b, sizeof b, "%02x", p[i]);
    s += b;
  }
  return s;
}

TEST(UwbctlProvision, ReleaseKeysAndHardwareRevisionFramedAndTheBoardsIdentityIsReported) {
  ASSERT_TRUE(ProtocolInit().ok());
  KeyPair identity;
  ASSERT_TRUE(GenerateKeyPair(&identity).ok());
  FakeBoard board(identity.public_key);
  ASSERT_FALSE(board.port().empty());
  Result<SerialConsole> console = SerialConsole::Open(board.port());
  ASSERT_TRUE(console.ok());
  ota::ReleasePublicKey k0{}, k1{};
  ota::ReleaseSecretKey sk{};
  ASSERT_TRUE(ota::GenerateReleaseKey(&k0, &sk).ok());
  ASSERT_TRUE(ota::GenerateReleaseKey(&k1, &sk).ok());
  // KEY.pub as `uwbctl firmware keygen` writes it: 64 hex digits and a newline (upper case is read too).
  std::string upper = HexOf(k1.data(), k1.size());
  for (char& c : upper) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  const Result<std::string> h0 = ReadReleaseKeyFile(KeyFile(HexOf(k0.data(), k0.size())));
  const Result<std::string> h1 = ReadReleaseKeyFile(KeyFile(upper));
  ASSERT_TRUE(h0.ok() && h1.ok());
  ProvisionRequest r;
  r.device_id = "deca000000000001";
  r.hardware_revision = 2;
  r.release_keys_hex = {*h0, *h1};
  r.reboot = false;
  const Result<ProvisionOutcome> out = RunProvisioning(*console, r);
  ASSERT_TRUE(out.ok()) << out.status().message();
  EXPECT_EQ(board.saves(), 1);
  const ProvisioningRecord saved = board.saved();
  EXPECT_EQ(saved.board.hardware_revision, 2);
  ASSERT_EQ(saved.board.release_key_count, 2);
  EXPECT_EQ(saved.board.release_keys[0], k0);
  EXPECT_EQ(saved.board.release_keys[1], k1);
  EXPECT_EQ(out->device_id, "deca000000000001");
  EXPECT_EQ(out->board_key, std::string(FingerprintOf(identity.public_key).data()));
  // Every line the tool sent carried a correct frame check.
  const std::vector<std::string> lines = board.received();
  ASSERT_FALSE(lines.empty());
  for (const std::string& l : lines) {
    const ConsoleFrame f = ParseConsoleFrame(l.data(), l.size());
    EXPECT_TRUE(f.framed && f.crc_ok) << l;
  }
  EXPECT_EQ(lines[1].rfind("discard *", 0), 0u) << "unsaved edits of a person are dropped first";
  // A third key is refused before anything is sent.
  r.release_keys_hex.push_back(*h0);
  EXPECT_EQ(RunProvisioning(*console, r).status().code(), StatusCode::kInvalidArgument);
  EXPECT_FALSE(ReadReleaseKeyFile(KeyFile(std::string(62, 'a'))).ok());
}

TEST(UwbctlProvision, RepliesWithABadCheckAreNotTrusted) {
  FakeBoard board;
  board.corrupt_replies = true;
  Result<SerialConsole> console = SerialConsole::Open(board.port());
  ASSERT_TRUE(console.ok());
  ProvisionRequest r;
  r.role = "tag";
  const Result<ProvisionOutcome> out = RunProvisioning(*console, r);
  ASSERT_FALSE(out.ok());
  EXPECT_EQ(out.status().code(), StatusCode::kDataLoss);
  EXPECT_NE(std::string(out.status().message()).find("CRC check"), std::string::npos) << out.status().message();
  EXPECT_EQ(board.saves(), 0);
  EXPECT_FALSE(SerialConsole::Unframe("ok").ok());
  EXPECT_EQ(*SerialConsole::Unframe(SerialConsole::Framed("ok saved")), "ok saved");
}

}  // namespace
}  // namespace uwb
