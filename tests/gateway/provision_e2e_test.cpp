// Provisioning of a factory-new board end to end, with real processes: uwbsim runs the paper room
// with its tag (board 1) factory-new and every board's console on a pseudo-terminal; the real
// `uwbctl provision --serial PTY` writes the gateway address, the gateway's public key, two
// release keys and the Wi-Fi credentials over it; the board appears pending in a real uwbd with the
// fingerprint uwbctl printed, is approved through REST, and ranges (its positions appear).
// Refusals over the same pty first: a wrong CRC, an oversize field and malformed keys are refused
// with a message naming the field, nothing is written, and the board stays unknown to uwbd.
// Run time: about 1.5 s on the 2-core CI machine (each wait below is bounded; the whole test by
// the ctest TIMEOUT of 60 s).
#include <gtest/gtest.h>

#include <cstdlib>
#include <fstream>
#include <regex>
#include <string>

#include "core/ota/firmware_image.h"
#include "core/protocol/protocol_init.h"
#include "sdk/uwbctl/provision/serial_console.h"
#include "tests/gateway/uwbd_live.h"
#include "tests/support/process_util.h"

namespace uwb::testing {
namespace {

const std::string kScenario = std::string(UWB_GATEWAY_TEST_DIR) + "/paper-room-static.toml";
const std::string kTagId = "0xdeca000000000001";  // board 1 of the scenario (kDeviceIdBase | 1)

std::string Hex(const uint8_t* p, size_t n) {
  std::string s;
  char b[3];
  for (size_t i = 0; i < n; ++i) {
    std::snprintf(b, sizeof b, "%02x", p[i]);
    s += b;
  }
  return s;
}

// A release key pair's KEY.pub as `uwbctl firmware keygen` writes it; returns its key id (hex).
std::string WriteReleaseKey(const std::string& path) {
  ota::ReleasePublicKey pub{};
  ota::ReleaseSecretKey sec{};
  EXPECT_TRUE(ota::GenerateReleaseKey(&pub, &sec).ok());
  std::ofstream(path) << Hex(pub.data(), pub.size()) << "\n";
  const ota::KeyId id = ota::ReleaseKeyId(pub);
  return Hex(id.data(), id.size());
}

json Device(uint16_t http, const std::string& token, const std::string& id) {
  const json j = GetJson(http, "/v1/devices", token);
  if (j.is_object() && j.contains("devices")) {
    for (const auto& d : j["devices"]) {
      if (d["id"] == id) return d;
    }
  }
  return json();
}

size_t ApprovedCount(uint16_t http, const std::string& token) {
  const json j = GetJson(http, "/v1/devices", token);
  size_t n = 0;
  if (j.is_object() && j.contains("devices")) {
    for (const auto& d : j["devices"]) n += d["state"] == "DEVICE_STATE_APPROVED" ? 1 : 0;
  }
  return n;
}

// The tag's latest server position is within 0.3 m of the scenario's truth (3, 4, 1).
bool HasPositionOf(uint16_t http, const std::string& token, const std::string& tag) {
  const json j = GetJson(http, "/v1/positions/latest", token);
  if (!j.is_object() || !j.contains("positions")) return false;
  for (const auto& p : j["positions"]) {
    if (!p.contains("tag_id") || p["tag_id"] != tag || p["source"] != "POSITION_SOURCE_SERVER") continue;
    const double dx = p["position"]["x_m"].get<double>() - 3.0, dy = p["position"]["y_m"].get<double>() - 4.0,
                 dz = p["position"]["z_m"].get<double>() - 1.0;
    return dx * dx + dy * dy + dz * dz < 0.3 * 0.3;
  }
  return false;
}

TEST(ProvisionEndToEnd, FactoryNewBoardIsProvisionedOverItsPtyAppearsPendingIsApprovedAndRanges) {
  ASSERT_TRUE(ProtocolInit().ok());
  const TempDir temp("uwb-provision-e2e");
  const std::string& dir = temp.path();
  Proc survey = Spawn({UWBSIM_BIN, "--scenario", kScenario, "--write-survey", dir + "/survey.csv", "--calibrated"},
                      dir + "/sim-survey.log");
  ASSERT_TRUE(WaitFor([&] { return ::waitpid(survey.pid, nullptr, WNOHANG) == survey.pid; }, 10000));
  // The five anchors enrol automatically; the sixth board (the new tag) must wait for an operator.
  Uwbd d = StartUwbd(dir, {"--enroll", "auto", "--enroll-auto-max-total", "5", "--survey", dir + "/survey.csv"});
  ASSERT_NE(d.udp, 0);
  const std::string token = AdminToken(dir);
  ASSERT_FALSE(token.empty());
  Proc sim = Spawn({UWBSIM_BIN, "--scenario", kScenario, "--gateway", "127.0.0.1:" + std::to_string(d.udp),
                    "--gateway-key", dir + "/state/gateway.pub", "--calibrated", "--quiet", "--console-pty",
                    "--factory-new", "1"},
                   dir + "/sim.log");
  std::string pty;
  ASSERT_TRUE(WaitFor([&] {
    std::smatch m;
    const std::string log = ReadFile(dir + "/sim.log");
    if (!std::regex_search(log, m, std::regex("board " + kTagId + ": console (\\S+) \\(factory-new\\)"))) return false;
    pty = m[1];
    return true;
  }, 10000)) << ReadFile(dir + "/sim.log");
  ASSERT_TRUE(WaitFor([&] { return ApprovedCount(d.http, token) == 5; }, 15000))
      << GetJson(d.http, "/v1/devices", token).dump();
  EXPECT_TRUE(Device(d.http, token, kTagId).is_null()) << "a factory-new board knows no gateway";

  // Refusals over the pty: each names the field, and nothing is written.
  {
    Result<SerialConsole> console = SerialConsole::Open(pty);
    ASSERT_TRUE(console.ok()) << console.status().message();
    const auto ms = std::chrono::milliseconds(3000);
    Result<std::string> before = console->Command("show", ms);
    ASSERT_TRUE(before.ok()) << before.status().message();
    EXPECT_NE(before->find("gateway=none"), std::string::npos) << *before;
    EXPECT_NE(before->find("release_keys=none"), std::string::npos) << *before;
    EXPECT_EQ(before->find("board_key=none"), std::string::npos) << "the identity key exists from first boot: " << *before;
    ASSERT_TRUE(console->Command("set gateway 127.0.0.1:" + std::to_string(d.udp), ms).ok());
    ASSERT_TRUE(console->Command("set pan 1", ms).ok());
    struct Refusal {
      std::string line, field;
    };
    for (const Refusal& r : {Refusal{"set wifi_ssid " + std::string(33, 's'), "wifi_ssid"},
                             Refusal{"set wifi_password " + std::string(65, 'p'), "wifi_password"},
                             Refusal{"set gateway_key 1234", "gateway_key"},
                             Refusal{"set release_key 0 " + std::string(64, 'z'), "release_key"},
                             Refusal{"set release_key 0 01" + std::string(62, '0'), "release_key"}}) {
      const Result<std::string> reply = console->Command(r.line, ms);
      ASSERT_FALSE(reply.ok()) << r.line;
      EXPECT_NE(std::string(reply.status().message()).find("error set " + r.field), std::string::npos)
          << reply.status().message();
    }
    // A line damaged on the way (one byte changed after its check was computed): refused as such.
    ASSERT_TRUE(console->Command("set short 5", ms).ok());
    std::string bad = SerialConsole::Framed("set role anchor");
    bad[4] = 'R';
    const Result<std::string> crc = console->SendLine(bad, ms);
    ASSERT_TRUE(crc.ok()) << crc.status().message();
    EXPECT_EQ(crc->rfind("error crc: ", 0), 0u) << *crc;
    EXPECT_TRUE(SerialConsole::Unframe(*crc).ok()) << "the refusal is framed: " << *crc;
    ASSERT_TRUE(console->Command("save", ms).ok());
    const Result<std::string> after = console->Command("show", ms);
    ASSERT_TRUE(after.ok());
    EXPECT_NE(after->find("gateway=none"), std::string::npos) << "the accepted gateway was dropped: " << *after;
    EXPECT_NE(after->find("pan=0xDECA"), std::string::npos) << *after;
    EXPECT_NE(after->find("role=tag"), std::string::npos) << *after;
    EXPECT_NE(after->find("short=0 "), std::string::npos) << *after;
    EXPECT_NE(after->find("unsaved=no"), std::string::npos) << *after;
  }
  // The real uwbctl with an oversize field: the board refuses it, uwbctl says which and saves nothing.
  const std::string k0 = WriteReleaseKey(dir + "/release0.pub"), k1 = WriteReleaseKey(dir + "/release1.pub");
  {
    ChildProcess tool(UWBCTL_BIN, {"provision", "--serial", pty, "--role", "tag", "--gateway",
                                   "127.0.0.1:" + std::to_string(d.udp), "--gateway-key", dir + "/state/gateway.pub",
                                   "--wifi-ssid", std::string(40, 'w')});
    EXPECT_NE(tool.WaitExit(std::chrono::seconds(20)), 0);
    EXPECT_NE(tool.output().find("wifi_ssid: 40 bytes, at most 32"), std::string::npos) << tool.output();
    EXPECT_NE(tool.output().find("nothing saved"), std::string::npos) << tool.output();
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  EXPECT_TRUE(Device(d.http, token, kTagId).is_null()) << "still unprovisioned: no Hello";

  // Provisioned: gateway, its key, two release keys, Wi-Fi; then the board reboots with them.
  ChildProcess tool(UWBCTL_BIN, {"provision", "--serial", pty, "--role", "tag", "--gateway",
                                 "127.0.0.1:" + std::to_string(d.udp), "--gateway-key", dir + "/state/gateway.pub",
                                 "--release-key", dir + "/release0.pub", "--release-key", dir + "/release1.pub",
                                 "--wifi-ssid", "sim-site"});
  ASSERT_EQ(tool.WaitExit(std::chrono::seconds(20)), 0) << tool.output();
  std::smatch m;
  const std::string out = tool.output();
  ASSERT_TRUE(std::regex_search(out, m, std::regex("board id=(0x[0-9a-f]{16}) key_fingerprint=([0-9a-f]{16})")))
      << out;
  EXPECT_EQ(m[1], kTagId);
  const std::string fingerprint = m[2];
  EXPECT_NE(out.find("release_keys=" + k0 + "," + k1), std::string::npos) << out;
  ASSERT_TRUE(WaitFor([&] { return ReadFile(dir + "/sim.log").find("rebooted from its console") != std::string::npos; }, 5000));
  EXPECT_NE(ReadFile(dir + "/sim.log").find(kTagId + ": rebooted from its console (ok, hardware revision 1, 2 release keys)"),
            std::string::npos)
      << ReadFile(dir + "/sim.log");

  // Pending, with the fingerprint uwbctl printed.
  ASSERT_TRUE(WaitFor([&] { return !Device(d.http, token, kTagId).is_null(); }, 10000))
      << GetJson(d.http, "/v1/devices", token).dump();
  const json pending = Device(d.http, token, kTagId);
  EXPECT_EQ(pending["state"], "DEVICE_STATE_PENDING") << pending.dump();
  EXPECT_EQ(pending["key_fingerprint"], fingerprint) << pending.dump();
  EXPECT_FALSE(HasPositionOf(d.http, token, kTagId));

  // Approved through REST, then it ranges: positions of this tag arrive.
  auto [code, body] = Http(d.http, boost::beast::http::verb::post, "/v1/devices/" + kTagId + ":approve",
                           R"({"role":"ROLE_TAG"})", token);
  ASSERT_EQ(code, 200) << body;
  EXPECT_TRUE(WaitFor([&] { return HasPositionOf(d.http, token, kTagId); }, 15000))
      << GetJson(d.http, "/v1/positions/latest", token).dump() << "\n" << ReadFile(dir + "/sim.log");
  EXPECT_EQ(Device(d.http, token, kTagId)["state"], "DEVICE_STATE_APPROVED");
  if (std::getenv("UWB_E2E_DUMP") != nullptr) {
    std::printf("%s\n---\n%s\n---\n%s\n", ReadFile(dir + "/sim.log").c_str(), out.c_str(),
                GetJson(d.http, "/v1/positions/latest", token).dump().c_str());
  }
  Terminate(&sim);
  Terminate(&d.proc);
}

}  // namespace
}  // namespace uwb::testing
