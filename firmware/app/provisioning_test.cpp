#include "firmware/app/provisioning.h"

#include <gtest/gtest.h>

#include <cstring>
#include <string>

#include "core/ota/firmware_image.h"
#include "core/protocol/protocol_init.h"

namespace uwb {
namespace {

// A console whose stored record is `*rec`; the staged record is copied back into `*rec` after the
// line, and "save" commits (as a platform whose store works).
ConsoleReply Line(const char* line, ProvisioningRecord* rec) {
  ProvisioningConsole c = MakeProvisioningConsole(*rec);
  const ConsoleReply r = HandleProvisioningLine(line, std::strlen(line), &c);
  *rec = c.staged;
  return r;
}
ConsoleReply Line(const std::string& line, ProvisioningConsole* c) {
  const ConsoleReply r = HandleProvisioningLine(line.data(), line.size(), c);
  if (r.action == ConsoleAction::kSave) CommitSaved(c);
  return r;
}
// `body` with its frame check.
std::string Framed(const std::string& body) {
  char crc[8];
  std::snprintf(crc, sizeof crc, " *%04X", ConsoleCrc16(body.data(), body.size()));
  return body + crc;
}
std::string Hex(const uint8_t* p, size_t n) {
  std::string s;
  char b[3];
  for (size_t i = 0; i < n; ++i) {
    std::snprintf(b, sizeof b, "%02x", p[i]);
    s += b;
  }
  return s;
}
ota::ReleasePublicKey NewReleaseKey() {
  ota::ReleasePublicKey pub{};
  ota::ReleaseSecretKey sec{};
  EXPECT_TRUE(ota::GenerateReleaseKey(&pub, &sec).ok());
  return pub;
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
                  "gateway=192.168.4.1:7710 gateway_key=" + fp + " wifi_ssid=site-net wifi_password=set "
                  "hardware_revision=1 release_keys=none board_key=none unsaved=no");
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
                        Case{"set gateway_key 0000000000000000000000000000000000000000000000000000000000000000",
                             "error set gateway_key: the all-zero key"},
                        Case{"set hardware_revision 0", "error set hardware_revision: \"0\" is not 1..65535"},
                        Case{"set release_key 0 abcd", "error set release_key 0: want 64 hex digits"},
                        Case{"set release_key 2 abcd", "error set release_key: index \"2\" is not 0..1"},
                        Case{"set release_key 0", "error set release_key: want <index 0|1> <64 hex digits>"},
                        Case{"clear wifi", "error clear: only \"clear release_keys\""},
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
  ProvisioningConsole c = MakeProvisioningConsole(rec);
  EXPECT_EQ(Text(HandleProvisioningLine(long_line.data(), long_line.size(), &c)).rfind("error command: line of", 0), 0u);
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
  bad[0] = 3;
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

namespace uwb {
namespace {

TEST(ProvisioningRecordV2, ReleaseKeysAndHardwareRevisionRoundTripAndV1Migrates) {
  ASSERT_TRUE(ProtocolInit().ok());
  ProvisioningRecord rec;
  rec.board.device_id = 0xDECA000000000001ull;
  rec.board.hardware_revision = 3;
  rec.board.release_keys[0] = NewReleaseKey();
  rec.board.release_keys[1] = NewReleaseKey();
  rec.board.release_key_count = 2;
  std::array<uint8_t, kProvisioningRecordBytes> buf{};
  ASSERT_EQ(EncodeProvisioningRecord(rec, buf).value(), 224u);
  EXPECT_EQ(buf[0], 2);
  EXPECT_EQ(buf[154], 3);
  EXPECT_EQ(buf[156], 2);
  EXPECT_EQ(buf[158], rec.board.release_keys[0][0]);
  EXPECT_EQ(buf[190], rec.board.release_keys[1][0]);
  ProvisioningRecord back;
  ASSERT_TRUE(DecodeProvisioningRecord(buf, &back).ok());
  EXPECT_EQ(back.board.hardware_revision, 3);
  EXPECT_EQ(back.board.release_key_count, 2);
  EXPECT_EQ(back.board.release_keys[0], rec.board.release_keys[0]);
  EXPECT_EQ(back.board.release_keys[1], rec.board.release_keys[1]);
  auto bad = buf;
  bad[156] = 3;
  EXPECT_EQ(DecodeProvisioningRecord(bad, &back).code(), StatusCode::kDataLoss);
  bad = buf;
  bad[154] = bad[155] = 0;
  EXPECT_EQ(DecodeProvisioningRecord(bad, &back).code(), StatusCode::kDataLoss);
  rec.board.release_key_count = 3;
  EXPECT_EQ(EncodeProvisioningRecord(rec, buf).status().code(), StatusCode::kInvalidArgument);

  // A version 1 record as the seed's firmware wrote it (156 bytes, layout of provisioning.h).
  std::array<uint8_t, kProvisioningRecordV1Bytes> v1{};
  v1[0] = 1;
  v1[1] = 3;  // anchor, has gateway
  v1[2] = 7;  // short 7
  v1[4] = 0xCA;
  v1[5] = 0xDE;
  v1[10] = 10;
  v1[13] = 5;
  v1[14] = 0x1E;
  v1[15] = 0x1E;  // port 7710
  v1[16] = 0x42;  // device id 0x42
  v1[24] = 0xAA;
  v1[56] = 3;
  std::memcpy(&v1[57], "net", 3);
  ASSERT_TRUE(DecodeProvisioningRecord(v1, &back).ok());
  EXPECT_TRUE(back.board.is_anchor);
  EXPECT_TRUE(back.board.has_gateway);
  EXPECT_EQ(back.board.short_address, 7);
  EXPECT_EQ(back.board.pan, 0xDECA);
  EXPECT_EQ(back.board.gateway, (hal::UdpEndpoint{{10, 0, 0, 5}, 7710}));
  EXPECT_EQ(back.board.device_id, 0x42u);
  EXPECT_EQ(back.board.gateway_public_key[0], 0xAA);
  EXPECT_STREQ(back.wifi_ssid.data(), "net");
  EXPECT_EQ(back.board.hardware_revision, 1);
  EXPECT_EQ(back.board.release_key_count, 0);
  // Re-encoded, it is a version 2 record.
  ASSERT_TRUE(EncodeProvisioningRecord(back, buf).ok());
  EXPECT_EQ(buf[0], 2);
  // A version 1 header with a version 2 size (or the reverse) is refused.
  std::array<uint8_t, kProvisioningRecordBytes> v1_long{};
  v1_long[0] = 1;
  EXPECT_EQ(DecodeProvisioningRecord(v1_long, &back).code(), StatusCode::kDataLoss);
  v1[0] = 2;
  EXPECT_EQ(DecodeProvisioningRecord(v1, &back).code(), StatusCode::kDataLoss);
}

TEST(ProvisioningConsoleCrc, CrcParametersAndFraming) {
  // The CRC-16/CCITT-FALSE check value, and the worked example of docs/protocol.md.
  EXPECT_EQ(ConsoleCrc16("123456789", 9), 0x29B1);
  EXPECT_EQ(Framed("show"), "show *" + [] {
    char b[5];
    std::snprintf(b, sizeof b, "%04X", ConsoleCrc16("show", 4));
    return std::string(b);
  }());
  // docs/protocol.md's worked example, line by line.
  ASSERT_TRUE(ProtocolInit().ok());
  ProvisioningConsole c = MakeProvisioningConsole(ProvisioningRecord{});
  EXPECT_EQ(Framed("show"), "show *7AC7");
  EXPECT_EQ(Framed("set pan 4660"), "set pan 4660 *D33A");
  EXPECT_EQ(Text(Line(std::string("set pan 4660 *D33A"), &c)), "ok *DBD6");
  const std::string r = Text(Line(std::string("set pan 4660 *D33B"), &c));
  EXPECT_EQ(r.substr(0, r.size() - 6),
            "error crc: the line's check D33B is not D33A (CRC-16/CCITT-FALSE of the bytes before \" *\"); "
            "nothing changed; unsaved changes discarded");
  const ConsoleFrame f = ParseConsoleFrame("show *ABCD", 10);
  EXPECT_TRUE(f.framed);
  EXPECT_EQ(f.body_len, 4u);
  EXPECT_EQ(f.received, 0xABCD);
  const ConsoleFrame plain = ParseConsoleFrame("show", 4);
  EXPECT_FALSE(plain.framed);
  EXPECT_TRUE(plain.crc_ok);
}

TEST(ProvisioningConsoleCrc, GoodCrcIsAnsweredFramedWrongCrcChangesNothingNoCrcIsForPeople) {
  ASSERT_TRUE(ProtocolInit().ok());
  ProvisioningConsole c = MakeProvisioningConsole(ProvisioningRecord{});
  // Good check: applied, the reply carries its own check.
  std::string r = Text(Line(Framed("set pan 4660"), &c));
  EXPECT_EQ(r, Framed("ok"));
  EXPECT_EQ(c.staged.board.pan, 4660);
  const ConsoleFrame rf = ParseConsoleFrame(r.data(), r.size());
  EXPECT_TRUE(rf.framed && rf.crc_ok);
  // Wrong check: refused with "error crc", nothing applied, and the unsaved pan is dropped too.
  std::string bad = Framed("set short 9");
  bad[bad.size() - 1] = bad[bad.size() - 1] == '0' ? '1' : '0';
  r = Text(Line(bad, &c));
  EXPECT_EQ(r.rfind("error crc: ", 0), 0u) << r;
  EXPECT_NE(r.find("unsaved changes discarded"), std::string::npos) << r;
  EXPECT_TRUE(ParseConsoleFrame(r.data(), r.size()).crc_ok) << "the error is framed too: " << r;
  EXPECT_EQ(c.staged.board.short_address, 0);
  EXPECT_EQ(c.staged.board.pan, 0xDECA);
  // A check that is not hex is a wrong check.
  r = Text(Line("set short 9 *12G4", &c));
  EXPECT_EQ(r.rfind("error crc: ", 0), 0u) << r;
  EXPECT_EQ(c.staged.board.short_address, 0);
  // The bytes the check covers matter: the check of "set short 9" on "set short 8".
  std::string moved = Framed("set short 9");
  moved[10] = '8';
  EXPECT_EQ(Text(Line(moved, &c)).rfind("error crc: ", 0), 0u);
  // No check: accepted (a person at a terminal), answered without one.
  r = Text(Line("set short 9", &c));
  EXPECT_EQ(r, "ok");
  EXPECT_EQ(c.staged.board.short_address, 9);
}

TEST(ProvisioningConsoleStaging, ARefusalDiscardsUnsavedChangesSoSaveCannotPersistAHalfSet) {
  ASSERT_TRUE(ProtocolInit().ok());
  ProvisioningConsole c = MakeProvisioningConsole(ProvisioningRecord{});
  EXPECT_EQ(Text(Line(Framed("set gateway 10.0.0.1:7710"), &c)), Framed("ok"));
  EXPECT_NE(Text(Line("show", &c)).find("unsaved=yes"), std::string::npos);
  EXPECT_EQ(Text(Line(Framed("set gateway_key 12"), &c)).rfind("error set gateway_key", 0), 0u);
  EXPECT_FALSE(c.staged.board.has_gateway) << "the accepted gateway is dropped with the refusal";
  EXPECT_EQ(Line("save", &c).action, ConsoleAction::kSave);
  EXPECT_FALSE(c.stored.board.has_gateway) << "save persisted nothing of the half-set";
  // Save, then edit and discard: back to the stored record.
  EXPECT_EQ(Text(Line("set pan 1", &c)), "ok");
  EXPECT_EQ(Line("save", &c).action, ConsoleAction::kSave);
  EXPECT_EQ(c.stored.board.pan, 1);
  EXPECT_EQ(Text(Line("set pan 2", &c)), "ok");
  EXPECT_EQ(Text(Line("discard", &c)), "ok discarded");
  EXPECT_EQ(c.staged.board.pan, 1);
  EXPECT_NE(Text(Line("show", &c)).find("unsaved=no"), std::string::npos);
}

TEST(ProvisioningConsoleReleaseKeys, SetShowClearAndEveryRejection) {
  ASSERT_TRUE(ProtocolInit().ok());
  ProvisioningConsole c = MakeProvisioningConsole(ProvisioningRecord{});
  const ota::ReleasePublicKey k0 = NewReleaseKey(), k1 = NewReleaseKey();
  const std::string h0 = Hex(k0.data(), k0.size()), h1 = Hex(k1.data(), k1.size());
  // Index 1 before index 0: refused.
  EXPECT_EQ(Text(Line("set release_key 1 " + h1, &c)).rfind("error set release_key 1: set release_key 0 first", 0), 0u);
  EXPECT_EQ(Text(Line(Framed("set release_key 0 " + h0), &c)), Framed("ok"));
  EXPECT_EQ(Text(Line(Framed("set release_key 1 " + h1), &c)), Framed("ok"));
  EXPECT_EQ(Text(Line("set hardware_revision 4", &c)), "ok");
  EXPECT_EQ(c.staged.board.release_key_count, 2);
  EXPECT_EQ(c.staged.board.release_keys[0], k0);
  EXPECT_EQ(c.staged.board.release_keys[1], k1);
  const ota::KeyId id0 = ota::ReleaseKeyId(k0), id1 = ota::ReleaseKeyId(k1);
  const std::string show = Text(Line("show", &c));
  EXPECT_NE(show.find("hardware_revision=4 release_keys=" + Hex(id0.data(), id0.size()) + "," +
                      Hex(id1.data(), id1.size()) + " "),
            std::string::npos)
      << show;
  EXPECT_EQ(Line("save", &c).action, ConsoleAction::kSave);
  // Replacing key 1 keeps the count.
  EXPECT_EQ(Text(Line("set release_key 1 " + h0, &c)).rfind("error set release_key 1: the same key as release_key 0", 0), 0u);
  // Rejections, each naming the field and changing nothing (the stored record stays, too).
  const ProvisioningRecord before = c.stored;
  const std::string small_order = "01" + std::string(62, '0');  // the identity point (order 1)
  const std::string not_canonical(64, 'f');                     // y >= p
  for (const std::string& line :
       {"set release_key 0 " + small_order, "set release_key 0 " + not_canonical,
        "set release_key 0 " + h0.substr(2), "set release_key 0 " + h0 + "00",
        "set release_key 0 " + std::string(63, 'a') + "g", "set release_key x " + h0,
        "set wifi_ssid " + std::string(33, 's'), "set wifi_password " + std::string(65, 'p')}) {
    EXPECT_EQ(Text(Line("set pan 77", &c)), "ok");
    const std::string r = Text(Line(Framed(line), &c));
    EXPECT_EQ(r.rfind("error set ", 0), 0u) << line << " -> " << r;
    const std::string field = line.substr(4, line.find(' ', 4) - 4);
    EXPECT_NE(r.find(field), std::string::npos) << "names " << field << ": " << r;
    EXPECT_TRUE(ParseConsoleFrame(r.data(), r.size()).crc_ok) << r;
    std::array<uint8_t, kProvisioningRecordBytes> a{}, b{};
    ASSERT_TRUE(EncodeProvisioningRecord(c.staged, a).ok());
    ASSERT_TRUE(EncodeProvisioningRecord(before, b).ok());
    EXPECT_EQ(a, b) << line;
  }
  EXPECT_NE(Text(Line("set release_key 0 " + small_order, &c)).find("small order"), std::string::npos);
  EXPECT_EQ(Text(Line("clear release_keys", &c)), "ok");
  EXPECT_EQ(c.staged.board.release_key_count, 0);
  EXPECT_NE(Text(Line("show", &c)).find("release_keys=none"), std::string::npos);
}

TEST(ProvisioningConsoleShow, BoardKeyFingerprint) {
  ASSERT_TRUE(ProtocolInit().ok());
  ProvisioningConsole c = MakeProvisioningConsole(ProvisioningRecord{});
  KeyPair kp;
  ASSERT_TRUE(GenerateKeyPair(&kp).ok());
  c.board_key = &kp.public_key;
  const std::string show = Text(Line(Framed("show"), &c));
  EXPECT_NE(show.find(std::string("board_key=") + FingerprintOf(kp.public_key).data() + " "), std::string::npos)
      << show;
  EXPECT_LE(show.size(), kConsoleReplyBytes - 1);
  // The longest show (every field at its widest, framed) is not cut.
  ProvisioningRecord wide;
  wide.board.device_id = ~0ull;
  wide.board.is_anchor = true;
  wide.board.short_address = wide.board.pan = 65535;
  wide.board.tx_antenna_delay_ticks = wide.board.rx_antenna_delay_ticks = 65535;
  wide.board.has_gateway = true;
  wide.board.gateway = hal::UdpEndpoint{{255, 255, 255, 255}, 65535};
  wide.board.gateway_public_key.fill(1);
  wide.board.hardware_revision = 65535;
  wide.board.release_keys[0] = NewReleaseKey();
  wide.board.release_keys[1] = NewReleaseKey();
  wide.board.release_key_count = 2;
  wide.wifi_ssid.fill('s');
  wide.wifi_ssid[kMaxWifiSsidBytes] = '\0';
  wide.wifi_password[0] = 'p';
  ProvisioningConsole w = MakeProvisioningConsole(wide);
  w.board_key = &kp.public_key;
  const std::string longest = Text(Line(Framed("show"), &w));
  EXPECT_NE(longest.find(" unsaved=no *"), std::string::npos) << longest;
  EXPECT_TRUE(ParseConsoleFrame(longest.data(), longest.size()).crc_ok);
}

}  // namespace
}  // namespace uwb
