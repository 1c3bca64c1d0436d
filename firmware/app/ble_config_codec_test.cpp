#include "firmware/app/ble_config_codec.h"

#include <gtest/gtest.h>

#include <vector>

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
  Status WriteGateway(const BleGatewayInfo& g) override {
    gateway = g;
    ++writes;
    return Status::Ok();
  }
  BleAnchorTable anchors;
  BleGatewayInfo gateway;
  int writes = 0;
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

}  // namespace
}  // namespace uwb
