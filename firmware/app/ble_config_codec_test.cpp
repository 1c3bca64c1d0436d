#include "firmware/app/ble_config_codec.h"

#include <gtest/gtest.h>

#include <vector>

#include "core/ota/firmware_image.h"
#include "core/protocol/protocol_init.h"

namespace uwb {
namespace {

BleAnchorTable PaperAnchors() {
  BleAnchorTable t;
  const float xyz[5][3] = {{0.81f, 3.63f, 3.01f}, {0.81f, 6.38f, 3.01f}, {6.31f, 7.66f, 2.83f},
                           {6.72f, 3.65f, 2.64f}, {2.77f, 0.07f, 0.91f}};
  t.count = 5;
  for (int i = 0; i < 5; ++i) {
    t.anchors[size_t(i)] = AnchorEntry{uint16_t(2 + i), xyz[i][0], xyz[i][1], xyz[i][2], uint16_t(16380 + i), 0};
  }
  return t;
}

TEST(BleConfigCodec, AnchorTableRoundTripsToTheMillimetre) {
  std::array<uint8_t, hal::kMaxGattValueBytes> buf{};
  const Result<size_t> n = EncodeBleAnchorTable(PaperAnchors(), buf);
  ASSERT_TRUE(n.ok());
  EXPECT_EQ(n.value(), 1 + 5 * kBleAnchorEntryBytes);
  EXPECT_EQ(buf[1], 2);     // id 2 little-endian
  EXPECT_EQ(buf[3], 0x2A);  // 810 mm = 0x032A
  BleAnchorTable t;
  ASSERT_TRUE(DecodeBleAnchorTable(std::span<const uint8_t>(buf.data(), n.value()), &t).ok());
  ASSERT_EQ(t.count, 5);
  EXPECT_EQ(t.anchors[4].id, 6);
  EXPECT_NEAR(t.anchors[2].y_m, 7.66f, 0.0005f);
  EXPECT_EQ(t.anchors[3].antenna_delay_ticks, 16383);
  // The largest table fits one ATT value.
  EXPECT_LE(1 + kMaxBleAnchors * kBleAnchorEntryBytes, hal::kMaxGattValueBytes);
}

TEST(BleConfigCodec, MalformedValuesAreRejected) {
  std::array<uint8_t, hal::kMaxGattValueBytes> buf{};
  const size_t n = EncodeBleAnchorTable(PaperAnchors(), buf).value();
  BleAnchorTable t;
  for (size_t len = 0; len < n; ++len) {
    EXPECT_FALSE(DecodeBleAnchorTable(std::span<const uint8_t>(buf.data(), len), &t).ok()) << len;
  }
  auto dup = buf;
  dup[1 + kBleAnchorEntryBytes] = 2;  // second anchor also id 2
  EXPECT_FALSE(DecodeBleAnchorTable(std::span<const uint8_t>(dup.data(), n), &t).ok());
  auto far = buf;
  far[6] = 0x7F;  // top byte of anchor 1 x: ~2e9 mm
  EXPECT_FALSE(DecodeBleAnchorTable(std::span<const uint8_t>(far.data(), n), &t).ok());
  BleAnchorTable big;
  big.count = kMaxBleAnchors + 1;
  EXPECT_FALSE(EncodeBleAnchorTable(big, buf).ok());

  BleGatewayInfo g;
  g.endpoint = hal::UdpEndpoint{{192, 168, 1, 10}, 7710};
  g.public_key[31] = 0xAB;
  std::array<uint8_t, 64> gb{};
  ASSERT_EQ(EncodeBleGateway(g, gb).value(), kBleGatewayBytes);
  BleGatewayInfo back;
  ASSERT_TRUE(DecodeBleGateway(std::span<const uint8_t>(gb.data(), kBleGatewayBytes), &back).ok());
  EXPECT_EQ(back.endpoint, g.endpoint);
  EXPECT_EQ(back.public_key, g.public_key);
  EXPECT_FALSE(DecodeBleGateway(std::span<const uint8_t>(gb.data(), kBleGatewayBytes - 1), &back).ok());
  gb[4] = gb[5] = 0;  // port 0
  EXPECT_FALSE(DecodeBleGateway(std::span<const uint8_t>(gb.data(), kBleGatewayBytes), &back).ok());
}

class Target final : public BleConfigTarget {
 public:
  BleAnchorTable ReadAnchors() override { return anchors; }
  Status WriteAnchors(const BleAnchorTable& t) override {
    anchors = t;
    ++writes;
    return Status::Ok();
  }
  BleGatewayInfo ReadGateway() override { return gateway; }
  BleProvisioningState ReadProvisioning() override { return state; }
  Status CommitProvisioning(const BleProvisioningEdit& e) override {
    ++commits;
    if (fail_commit) return Status(StatusCode::kUnavailable, "flash busy");
    committed = e;
    return Status::Ok();
  }
  BleAnchorTable anchors;
  BleGatewayInfo gateway;
  BleProvisioningState state;
  BleProvisioningEdit committed;
  bool fail_commit = false;
  int writes = 0, commits = 0;
};

TEST(BleConfigService, DispatchesReadsAndValidatedWrites) {
  Target target;
  BleConfigService svc(&target);
  std::array<uint8_t, hal::kMaxGattValueBytes> buf{};
  const size_t n = EncodeBleAnchorTable(PaperAnchors(), buf).value();
  ASSERT_TRUE(svc.OnWrite(kBleAnchorTable, buf.data(), n).ok());
  EXPECT_EQ(target.anchors.count, 5);
  EXPECT_FALSE(svc.OnWrite(kBleAnchorTable, buf.data(), n - 3).ok());  // refused, table kept
  EXPECT_EQ(target.writes, 1);
  std::array<uint8_t, hal::kMaxGattValueBytes> rd{};
  const Result<size_t> r = svc.OnRead(kBleAnchorTable, rd.data(), rd.size());
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(std::vector<uint8_t>(rd.begin(), rd.begin() + long(r.value())),
            std::vector<uint8_t>(buf.begin(), buf.begin() + long(n)));
  EXPECT_EQ(svc.OnRead(99, rd.data(), rd.size()).status().code(), StatusCode::kNotFound);
  EXPECT_EQ(svc.OnRead(kBleGateway, rd.data(), 10).status().code(), StatusCode::kResourceExhausted);
}

std::vector<uint8_t> WifiValue(const std::string& ssid, const std::string& pw) {
  std::vector<uint8_t> v{uint8_t(ssid.size())};
  v.insert(v.end(), ssid.begin(), ssid.end());
  v.push_back(uint8_t(pw.size()));
  v.insert(v.end(), pw.begin(), pw.end());
  return v;
}

TEST(BleProvisioningCodec, WifiReleaseKeysAndIdentityValues) {
  ASSERT_TRUE(ProtocolInit().ok());
  BleWifi w;
  const std::vector<uint8_t> v = WifiValue("site net", "hunter22");
  ASSERT_TRUE(DecodeBleWifiWrite(v, &w).ok());
  EXPECT_EQ(std::string(w.ssid.data(), w.ssid_len), "site net");
  EXPECT_EQ(std::string(w.password.data(), w.password_len), "hunter22");
  std::array<uint8_t, 64> buf{};
  const size_t n = EncodeBleWifiRead(w, buf).value();
  EXPECT_EQ(n, 10u);  // length, 8 ssid bytes, password_set: the password is never read back
  EXPECT_EQ(buf[9], 1);
  for (const std::vector<uint8_t>& bad :
       {WifiValue("", "x"), WifiValue(std::string(33, 's'), ""), WifiValue("net", std::string(65, 'p')),
        std::vector<uint8_t>{3, 'a', 'b'}, WifiValue(std::string("a\0b", 3), "")}) {
    EXPECT_EQ(DecodeBleWifiWrite(bad, &w).code(), StatusCode::kInvalidArgument);
  }
  std::vector<uint8_t> extra = WifiValue("net", "pw");
  extra.push_back(0);
  EXPECT_FALSE(DecodeBleWifiWrite(extra, &w).ok());

  ota::ReleasePublicKey k0{}, k1{};
  ota::ReleaseSecretKey sk{};
  ASSERT_TRUE(ota::GenerateReleaseKey(&k0, &sk).ok());
  ASSERT_TRUE(ota::GenerateReleaseKey(&k1, &sk).ok());
  BleReleaseKeys keys;
  keys.count = 2;
  keys.keys[0] = k0;
  keys.keys[1] = k1;
  std::array<uint8_t, 65> kb{};
  ASSERT_EQ(EncodeBleReleaseKeys(keys, kb).value(), 65u);
  BleReleaseKeys back;
  ASSERT_TRUE(DecodeBleReleaseKeys(kb, &back).ok());
  EXPECT_EQ(back.count, 2);
  EXPECT_EQ(back.keys[1], k1);
  EXPECT_FALSE(DecodeBleReleaseKeys(std::span<const uint8_t>(kb.data(), 64), &back).ok());
  auto small = kb;
  std::fill(small.begin() + 1, small.begin() + 33, 0);
  small[1] = 1;  // the identity point: small order
  const Status so = DecodeBleReleaseKeys(small, &back);
  EXPECT_NE(std::string(so.message()).find("small order"), std::string::npos) << so.message();
  auto dup = kb;
  std::copy(kb.begin() + 1, kb.begin() + 33, dup.begin() + 33);
  EXPECT_FALSE(DecodeBleReleaseKeys(dup, &back).ok());
  const uint8_t three[1] = {3};
  EXPECT_FALSE(DecodeBleReleaseKeys(three, &back).ok());
  const uint8_t none[1] = {0};
  ASSERT_TRUE(DecodeBleReleaseKeys(none, &back).ok());
  EXPECT_EQ(back.count, 0);

  BleIdentity id;
  id.device_id = 0xDECA000000000001ull;
  id.hardware_revision = 3;
  id.has_key = true;
  id.window_open = true;
  id.key.fill(0x42);
  std::array<uint8_t, kBleIdentityBytes> ib{};
  ASSERT_EQ(EncodeBleIdentity(id, ib).value(), 43u);
  EXPECT_EQ(ib[0], 0x01);
  EXPECT_EQ(ib[7], 0xDE);
  EXPECT_EQ(ib[10], 3);
  BleIdentity idb;
  ASSERT_TRUE(DecodeBleIdentity(ib, &idb).ok());
  EXPECT_EQ(idb.device_id, id.device_id);
  EXPECT_EQ(idb.hardware_revision, 3);
  EXPECT_TRUE(idb.has_key && idb.window_open && !idb.staged);
  EXPECT_EQ(idb.key, id.key);
}

TEST(BleConfigService, ProvisioningIsStagedThenCommittedTogetherAndOnlyWhileTheWindowIsOpen) {
  ASSERT_TRUE(ProtocolInit().ok());
  Target target;
  BleConfigService svc(&target);
  svc.OnConnectionChanged(true);
  BleGatewayInfo g;
  g.endpoint = hal::UdpEndpoint{{10, 0, 0, 2}, 7710};
  g.public_key.fill(0x11);
  std::array<uint8_t, kBleGatewayBytes> gb{};
  ASSERT_TRUE(EncodeBleGateway(g, gb).ok());
  const std::vector<uint8_t> wifi = WifiValue("site", "pw");
  // Window closed (a provisioned board): refused, nothing staged.
  Status s = svc.OnWrite(kBleGateway, gb.data(), gb.size());
  EXPECT_EQ(s.code(), StatusCode::kFailedPrecondition);
  EXPECT_NE(std::string(s.message()).find("window closed"), std::string::npos);
  EXPECT_FALSE(svc.staged().has_gateway);
  target.state.identity.window_open = true;
  ASSERT_TRUE(svc.OnWrite(kBleGateway, gb.data(), gb.size()).ok());
  ASSERT_TRUE(svc.OnWrite(kBleWifi, wifi.data(), wifi.size()).ok());
  EXPECT_EQ(target.commits, 0) << "nothing is committed before kBleCommit";
  // Reads show the staged values; the identity and commit characteristics say changes are staged.
  std::array<uint8_t, hal::kMaxGattValueBytes> rd{};
  Result<size_t> r = svc.OnRead(kBleGateway, rd.data(), rd.size());
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(std::vector<uint8_t>(rd.begin(), rd.begin() + long(r.value())), std::vector<uint8_t>(gb.begin(), gb.end()));
  r = svc.OnRead(kBleCommit, rd.data(), rd.size());
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(rd[0], 3);
  r = svc.OnRead(kBleIdentity, rd.data(), rd.size());
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(rd[10] & 4, 4);
  // A bad value is refused and leaves the staged ones.
  const uint8_t bad_keys[2] = {1, 0};
  EXPECT_FALSE(svc.OnWrite(kBleReleaseKeys, bad_keys, 2).ok());
  EXPECT_FALSE(svc.staged().has_release_keys);
  EXPECT_TRUE(svc.staged().has_gateway);
  const uint8_t identity_write[1] = {0};
  EXPECT_FALSE(svc.OnWrite(kBleIdentity, identity_write, 1).ok());
  const uint8_t bad_commit[1] = {7};
  EXPECT_FALSE(svc.OnWrite(kBleCommit, bad_commit, 1).ok());
  // A commit that fails keeps the staged values; one that works hands them over together.
  target.fail_commit = true;
  const uint8_t commit[1] = {1};
  EXPECT_EQ(svc.OnWrite(kBleCommit, commit, 1).code(), StatusCode::kUnavailable);
  EXPECT_TRUE(svc.staged().has_gateway);
  target.fail_commit = false;
  ASSERT_TRUE(svc.OnWrite(kBleCommit, commit, 1).ok());
  EXPECT_TRUE(target.committed.has_gateway && target.committed.has_wifi && !target.committed.has_release_keys);
  EXPECT_EQ(target.committed.gateway.endpoint, g.endpoint);
  EXPECT_EQ(std::string(target.committed.wifi.password.data(), target.committed.wifi.password_len), "pw");
  EXPECT_FALSE(svc.staged().has_gateway);
  EXPECT_EQ(svc.OnWrite(kBleCommit, commit, 1).code(), StatusCode::kFailedPrecondition) << "nothing staged";
  // Discard and disconnect drop staged values.
  ASSERT_TRUE(svc.OnWrite(kBleWifi, wifi.data(), wifi.size()).ok());
  const uint8_t discard[1] = {0};
  ASSERT_TRUE(svc.OnWrite(kBleCommit, discard, 1).ok());
  EXPECT_FALSE(svc.staged().has_wifi);
  ASSERT_TRUE(svc.OnWrite(kBleWifi, wifi.data(), wifi.size()).ok());
  svc.OnConnectionChanged(false);
  EXPECT_FALSE(svc.staged().has_wifi);
  EXPECT_EQ(target.commits, 2);
}

}  // namespace
}  // namespace uwb
