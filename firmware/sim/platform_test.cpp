// SimStorage, SimFlash, SimBle, SimUdp, SimIo: the host implementations of the small hal interfaces.
#include <gtest/gtest.h>

#include <vector>

#include "firmware/sim/sim_ble.h"
#include "firmware/sim/sim_flash.h"
#include "firmware/sim/sim_io.h"
#include "firmware/sim/sim_storage.h"
#include "firmware/sim/sim_udp.h"

namespace uwb::sim {
namespace {

TEST(SimStorage, TornWriteLandsOnlyAPrefix) {
  const uint8_t old_bytes[8] = {1, 1, 1, 1, 1, 1, 1, 1};
  const uint8_t new_bytes[8] = {9, 9, 9, 9, 9, 9, 9, 9};
  for (size_t tear = 0; tear <= 8; ++tear) {
    SimStorage s(64);
    ASSERT_TRUE(s.Write(10, old_bytes, 8).ok());
    s.ArmTear(tear);
    const Status st = s.Write(10, new_bytes, 8);
    EXPECT_EQ(st.ok(), tear == 8) << tear;
    uint8_t out[8];
    ASSERT_TRUE(s.Read(10, out, 8).ok());
    for (size_t i = 0; i < 8; ++i) EXPECT_EQ(out[i], i < tear ? 9 : 1) << tear << " " << i;
    // One-shot: the next write completes.
    EXPECT_TRUE(s.Write(10, new_bytes, 8).ok());
  }
  SimStorage s(16);
  uint8_t b[4];
  EXPECT_EQ(s.Read(14, b, 4).code(), StatusCode::kOutOfRange);
  EXPECT_EQ(s.Write(17, b, 0).code(), StatusCode::kOutOfRange);
  ASSERT_TRUE(s.Read(0, b, 4).ok());
  EXPECT_EQ(b[0], 0xFF);
}

TEST(SimFlash, NorSemanticsAndBootSlot) {
  SimFlash f(2, 256, 0);
  const uint8_t a[2] = {0xF0, 0x0F};
  const uint8_t b[2] = {0x3C, 0xFF};
  EXPECT_EQ(f.Write(0, 0, a, 2).code(), StatusCode::kFailedPrecondition);  // running slot
  ASSERT_TRUE(f.Write(1, 0, a, 2).ok());
  ASSERT_TRUE(f.Write(1, 0, b, 2).ok());
  uint8_t out[2];
  ASSERT_TRUE(f.Read(1, 0, out, 2).ok());
  EXPECT_EQ(out[0], 0x30);  // bits only cleared
  EXPECT_EQ(out[1], 0x0F);
  ASSERT_TRUE(f.Erase(1).ok());
  ASSERT_TRUE(f.Read(1, 0, out, 2).ok());
  EXPECT_EQ(out[0], 0xFF);
  EXPECT_EQ(f.Write(1, 255, a, 2).code(), StatusCode::kOutOfRange);
  EXPECT_EQ(f.MarkBoot(2).code(), StatusCode::kInvalidArgument);
  ASSERT_TRUE(f.MarkBoot(1).ok());
  EXPECT_EQ(f.RunningSlot(), 0);
  f.Reboot();
  EXPECT_EQ(f.RunningSlot(), 1);
}

// The peripheral side a BleTransport drives: records what the central did.
class RecordingGattHandler final : public hal::BleGattHandler {
 public:
  Result<size_t> OnRead(uint16_t id, uint8_t* out, size_t capacity) override {
    if (id != 7) return Status(StatusCode::kNotFound, "unknown characteristic");
    if (capacity < 3) return Status(StatusCode::kResourceExhausted, "small");
    out[0] = 1;
    out[1] = 2;
    out[2] = 3;
    return size_t{3};
  }
  Status OnWrite(uint16_t id, const uint8_t* data, size_t len) override {
    written.assign(data, data + len);
    written_id = id;
    return Status::Ok();
  }
  void OnConnectionChanged(bool c) override { connected = c; }
  std::vector<uint8_t> written;
  uint16_t written_id = 0;
  bool connected = false;
};

TEST(SimBle, CentralReachesTheHandlerOnlyWhileConnected) {
  SimBle ble;
  RecordingGattHandler h;
  uint8_t buf[hal::kMaxGattValueBytes + 1] = {};
  EXPECT_EQ(ble.Connect().code(), StatusCode::kFailedPrecondition);  // not advertising
  EXPECT_EQ(ble.Start(nullptr).code(), StatusCode::kInvalidArgument);
  ASSERT_TRUE(ble.Start(&h).ok());
  EXPECT_EQ(ble.Start(&h).code(), StatusCode::kFailedPrecondition);
  EXPECT_TRUE(ble.advertising());
  EXPECT_EQ(ble.Read(7, buf, sizeof buf).status().code(), StatusCode::kFailedPrecondition);
  EXPECT_EQ(ble.Notify(7, buf, 1).code(), StatusCode::kFailedPrecondition);
  ASSERT_TRUE(ble.Connect().ok());
  EXPECT_TRUE(h.connected);
  EXPECT_TRUE(ble.connected());
  const Result<size_t> n = ble.Read(7, buf, sizeof buf);
  ASSERT_TRUE(n.ok());
  EXPECT_EQ(n.value(), 3u);
  EXPECT_EQ(buf[2], 3);
  EXPECT_EQ(ble.Read(8, buf, sizeof buf).status().code(), StatusCode::kNotFound);
  const uint8_t v[2] = {0xAB, 0xCD};
  ASSERT_TRUE(ble.Write(2, v, 2).ok());
  EXPECT_EQ(h.written_id, 2);
  EXPECT_EQ(h.written, (std::vector<uint8_t>{0xAB, 0xCD}));
  EXPECT_EQ(ble.Write(2, buf, sizeof buf).code(), StatusCode::kInvalidArgument);  // > 244 bytes
  ASSERT_TRUE(ble.Notify(9, v, 2).ok());
  EXPECT_EQ(ble.last_notify_id(), 9);
  EXPECT_EQ(ble.last_notify_size(), 2u);
  EXPECT_EQ(ble.last_notify_data()[1], 0xCD);
  ble.Stop();
  EXPECT_FALSE(h.connected);
  EXPECT_FALSE(ble.advertising());
  ASSERT_TRUE(ble.Start(&h).ok());  // restartable (a board reboot)
  EXPECT_TRUE(ble.advertising());
}

TEST(SimUdp, HookQueueAndErrors) {
  SimUdp u(2);
  const uint8_t d[3] = {1, 2, 3};
  EXPECT_EQ(u.Send(d, 3).code(), StatusCode::kFailedPrecondition);
  hal::UdpEndpoint gw{{10, 0, 0, 1}, 9000};
  ASSERT_TRUE(u.SetGateway(gw).ok());
  std::vector<uint8_t> got;
  u.SetSendHook([&](const hal::UdpEndpoint& to, std::span<const uint8_t> p) {
    EXPECT_EQ(to, gw);
    got.assign(p.begin(), p.end());
  });
  ASSERT_TRUE(u.Send(d, 3).ok());
  EXPECT_EQ(got.size(), 3u);
  u.SetLinkUp(false);
  EXPECT_EQ(u.Send(d, 3).code(), StatusCode::kUnavailable);
  uint8_t buf[2];
  EXPECT_EQ(*u.Receive(buf, 2), 0u);
  EXPECT_TRUE(u.Deliver(std::span<const uint8_t>(d, 2)));
  EXPECT_TRUE(u.Deliver(std::span<const uint8_t>(d, 3)));
  EXPECT_FALSE(u.Deliver(std::span<const uint8_t>(d, 1)));  // queue of 2 full
  EXPECT_EQ(*u.Receive(buf, 2), 2u);
  EXPECT_EQ(u.Receive(buf, 2).status().code(), StatusCode::kResourceExhausted);
}

TEST(SimIo, LedsAndButtons) {
  SimIo io(2, 1);
  io.SetLed(1, true);
  io.SetLed(5, true);  // ignored
  EXPECT_TRUE(io.led(1));
  EXPECT_FALSE(io.led(0));
  EXPECT_FALSE(io.ButtonPressed(0));
  io.SetButton(0, true);
  EXPECT_TRUE(io.ButtonPressed(0));
  EXPECT_FALSE(io.ButtonPressed(3));
}

}  // namespace
}  // namespace uwb::sim
