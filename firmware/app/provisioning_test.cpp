#include "firmware/app/provisioning.h"

#include <gtest/gtest.h>

#include <cstring>
#include <string>

#include "core/protocol/protocol_init.h"

namespace uwb {
namespace {

ConsoleReply Line(const char* line, ProvisioningRecord* rec) {
  return HandleProvisioningLine(line, std::strlen(line), rec);
}

std::string Text(const ConsoleReply& r) { return std::string(r.text.data()); }

TEST(Provisioning, ConsoleSetsEveryFieldAndShowReportsIt) {
  ASSERT_TRUE(ProtocolInit().ok());
  ProvisioningRecord rec;
  for (const char* line :
       {"set role anchor", "set device_id 00000000DECA0001", "set short 7", "set pan 57034",
        "set antenna_delay 16390 16380", "set gateway 192.168.4.1:7710",
        "set gateway_key 0102030405060708090a0b0c0d0e0f101112131415161718191a1b1c1d1e1f20",
        "set wifi_ssid site-net", "set wifi_password hunter22"}) {
    const ConsoleReply r = Line(line, &rec);
    EXPECT_EQ(Text(r), "ok") << line;
    EXPECT_EQ(r.action, ConsoleAction::kNone);
  }
  EXPECT_TRUE(rec.board.is_anchor);
  EXPECT_EQ(rec.board.device_id, 0xDECA0001u);
  EXPECT_EQ(rec.board.short_address, 7);
  EXPECT_EQ(rec.board.pan, 0xDECA);
  EXPECT_EQ(rec.board.tx_antenna_delay_ticks, 16390);
  EXPECT_EQ(rec.board.rx_antenna_delay_ticks, 16380);
  EXPECT_TRUE(rec.board.has_gateway);
  EXPECT_EQ(rec.board.gateway, (hal::UdpEndpoint{{192, 168, 4, 1}, 7710}));
  EXPECT_EQ(rec.board.gateway_public_key[0], 1);
  EXPECT_EQ(rec.board.gateway_public_key[31], 0x20);
  const std::string show = Text(Line("show", &rec));
  const std::string fp = FingerprintOf(rec.board.gateway_public_key).data();
  EXPECT_EQ(show, "ok device_id=00000000deca0001 role=anchor short=7 pan=0xDECA antenna_delay=16390/16380 "
                  "gateway=192.168.4.1:7710 gateway_key=" + fp + " wifi_ssid=site-net wifi_password=set");
  EXPECT_EQ(Line("save", &rec).action, ConsoleAction::kSave);
  EXPECT_EQ(Line("reboot", &rec).action, ConsoleAction::kReboot);
  EXPECT_EQ(Text(Line("set gateway none", &rec)), "ok");
  EXPECT_FALSE(rec.board.has_gateway);
  EXPECT_EQ(Text(Line("set wifi_password", &rec)), "ok");
  EXPECT_EQ(rec.wifi_password[0], '\0');
}

TEST(Provisioning, BadLinesAreRefusedByNameAndChangeNothing) {
  ProvisioningRecord rec;
  rec.board.short_address = 3;
  const ProvisioningRecord before = rec;
  struct Case { const char* line; const char* reply_prefix; };
  for (const Case& c : {Case{"", "error command: empty line"},
                        Case{"frobnicate", "error command: unknown \"frobnicate\""},
                        Case{"show me", "error show: takes no arguments"},
                        Case{"set", "error set: missing field name"},
                        Case{"set colour red", "error set: unknown field \"colour\""},
                        Case{"set role", "error set role: missing value"},
                        Case{"set role gateway", "error set role: \"gateway\" is not anchor or tag"},
                        Case{"set short 65536", "error set short: \"65536\" is not 0..65535"},
                        Case{"set short -1", "error set short: \"-1\" is not 0..65535"},
                        Case{"set short 1 2", "error set short: one value expected"},
                        Case{"set antenna_delay 16385", "error set antenna_delay: want <tx> <rx>"},
                        Case{"set gateway 10.0.0.1", "error set gateway: \"10.0.0.1\" is not A.B.C.D:PORT"},
                        Case{"set gateway 10.0.0.256:7710", "error set gateway: \"10.0.0.256:7710\""},
                        Case{"set gateway 10.0.0.1:0", "error set gateway: \"10.0.0.1:0\""},
                        Case{"set gateway_key abcd", "error set gateway_key: want 64 hex digits, got 4"},
                        Case{"set device_id 12345678901234zz", "error set device_id"},
                        Case{"set wifi_ssid 0123456789012345678901234567890123", "error set wifi_ssid: 34 bytes, at most 32"}}) {
    const ConsoleReply r = Line(c.line, &rec);
    EXPECT_EQ(Text(r).rfind(c.reply_prefix, 0), 0u) << c.line << " -> " << Text(r);
    EXPECT_EQ(r.action, ConsoleAction::kNone);
  }
  EXPECT_EQ(rec.board.short_address, before.board.short_address);
  EXPECT_FALSE(rec.board.has_gateway);
  EXPECT_EQ(rec.wifi_ssid[0], '\0');
  const std::string long_line(kMaxConsoleLineBytes + 1, 'x');
  EXPECT_EQ(Text(HandleProvisioningLine(long_line.data(), long_line.size(), &rec)).rfind("error command: line of", 0), 0u);
}

TEST(Provisioning, RecordRoundTripsAndRejectsCorruption) {
  ProvisioningRecord rec;
  rec.board.device_id = 0x0123456789ABCDEFull;
  rec.board.is_anchor = true;
  rec.board.short_address = 0x1234;
  rec.board.has_gateway = true;
  rec.board.gateway = hal::UdpEndpoint{{10, 1, 2, 3}, 7710};
  rec.board.gateway_public_key.fill(0xAB);
  std::memcpy(rec.wifi_ssid.data(), "net", 3);
  std::memcpy(rec.wifi_password.data(), "pw", 2);
  std::array<uint8_t, kProvisioningRecordBytes> buf{};
  ASSERT_EQ(EncodeProvisioningRecord(rec, buf).value(), kProvisioningRecordBytes);
  EXPECT_EQ(buf[16], 0xEF);  // device id little-endian
  ProvisioningRecord back;
  ASSERT_TRUE(DecodeProvisioningRecord(buf, &back).ok());
  EXPECT_EQ(back.board.device_id, rec.board.device_id);
  EXPECT_TRUE(back.board.is_anchor);
  EXPECT_EQ(back.board.short_address, 0x1234);
  EXPECT_EQ(back.board.gateway, rec.board.gateway);
  EXPECT_EQ(back.board.gateway_public_key, rec.board.gateway_public_key);
  EXPECT_STREQ(back.wifi_ssid.data(), "net");
  EXPECT_STREQ(back.wifi_password.data(), "pw");

  std::array<uint8_t, 8> small{};
  EXPECT_EQ(EncodeProvisioningRecord(rec, small).status().code(), StatusCode::kResourceExhausted);
  EXPECT_EQ(DecodeProvisioningRecord(std::span<const uint8_t>(buf.data(), buf.size() - 1), &back).code(),
            StatusCode::kDataLoss);
  auto bad = buf;
  bad[0] = 2;
  EXPECT_EQ(DecodeProvisioningRecord(bad, &back).code(), StatusCode::kDataLoss);
  bad = buf;
  bad[56] = 33;  // ssid length beyond its field
  EXPECT_EQ(DecodeProvisioningRecord(bad, &back).code(), StatusCode::kDataLoss);
  bad = buf;
  bad[14] = bad[15] = 0;  // gateway port 0
  EXPECT_EQ(DecodeProvisioningRecord(bad, &back).code(), StatusCode::kDataLoss);
}

}  // namespace
}  // namespace uwb
