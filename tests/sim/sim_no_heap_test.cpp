// A 60 s simulated run makes no heap allocation inside the firmware code.
//
// Every hal object handed to the firmware Board is a decorator that marks where firmware code runs:
// calls INTO the firmware (radio events, timer expiries) raise a depth counter, calls from the
// firmware back into the simulated platform (which allocates freely: frames on the air, event
// queue) lower it to zero for their duration. The global operator new counts allocations made
// while the depth is positive, i.e. by firmware code itself.
#include <gtest/gtest.h>

#include <array>
#include <cstdlib>
#include <memory>
#include <new>
#include <vector>

#include "firmware/app/ble_config_codec.h"
#include "firmware/app/board.h"
#include "firmware/sim/uwbsim/sim_site.h"
#include "tests/sim/sim_test_util.h"

namespace {
int g_firmware_depth = 0;
uint64_t g_firmware_allocations = 0;
}  // namespace

void* operator new(std::size_t n) {
  if (g_firmware_depth > 0) ++g_firmware_allocations;
  if (void* p = std::malloc(n == 0 ? 1 : n)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t n) { return operator new(n); }
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }

namespace uwb {
namespace {

struct InFirmware {
  InFirmware() { ++g_firmware_depth; }
  ~InFirmware() { --g_firmware_depth; }
};
struct InPlatform {
  int saved = g_firmware_depth;
  InPlatform() { g_firmware_depth = 0; }
  ~InPlatform() { g_firmware_depth = saved; }
};

class MarkedRadio final : public hal::Radio, public hal::RadioEventSink {
 public:
  explicit MarkedRadio(hal::Radio* inner) : inner_(inner) {}
  void SetEventSink(hal::RadioEventSink* sink) override {
    sink_ = sink;
    InPlatform p;
    inner_->SetEventSink(sink ? this : nullptr);
  }
  void OnRadioEvent(hal::RadioEvent e) override {
    InFirmware f;
    if (sink_) sink_->OnRadioEvent(e);
  }
  Status Configure(const hal::PhyConfig& phy) override { InPlatform p; return inner_->Configure(phy); }
  const hal::PhyConfig& phy() const override { InPlatform p; return inner_->phy(); }
  void SetAntennaDelays(uint16_t tx, uint16_t rx) override { InPlatform p; inner_->SetAntennaDelays(tx, rx); }
  uint64_t DeviceTime() const override { InPlatform p; return inner_->DeviceTime(); }
  Status Transmit(const uint8_t* d, size_t n, const hal::TxRequest& r) override {
    InPlatform p;
    return inner_->Transmit(d, n, r);
  }
  Status StartReceive(uint32_t t) override { InPlatform p; return inner_->StartReceive(t); }
  void Idle() override { InPlatform p; inner_->Idle(); }
  size_t ReadRxFrame(uint8_t* o, size_t c) const override { InPlatform p; return inner_->ReadRxFrame(o, c); }
  uint64_t RxTimestamp() const override { InPlatform p; return inner_->RxTimestamp(); }
  uint64_t TxTimestamp() const override { InPlatform p; return inner_->TxTimestamp(); }
  hal::RxDiagnostics ReadRxDiagnostics() const override { InPlatform p; return inner_->ReadRxDiagnostics(); }

 private:
  hal::Radio* inner_;
  hal::RadioEventSink* sink_ = nullptr;
};

class MarkedClock final : public hal::Clock, public hal::TimerSink {
 public:
  explicit MarkedClock(hal::Clock* inner) : inner_(inner) {}
  int64_t NowNs() const override { InPlatform p; return inner_->NowNs(); }
  void SetTimerSink(hal::TimerSink* sink) override {
    sink_ = sink;
    InPlatform p;
    inner_->SetTimerSink(sink ? this : nullptr);
  }
  void OnTimer() override {
    InFirmware f;
    if (sink_) sink_->OnTimer();
  }
  void SetTimer(int64_t d) override { InPlatform p; inner_->SetTimer(d); }
  void CancelTimer() override { InPlatform p; inner_->CancelTimer(); }

 private:
  hal::Clock* inner_;
  hal::TimerSink* sink_ = nullptr;
};

class MarkedStorage final : public hal::Storage {
 public:
  explicit MarkedStorage(hal::Storage* inner) : inner_(inner) {}
  size_t Size() const override { InPlatform p; return inner_->Size(); }
  Status Read(size_t o, uint8_t* d, size_t n) const override { InPlatform p; return inner_->Read(o, d, n); }
  Status Write(size_t o, const uint8_t* d, size_t n) override { InPlatform p; return inner_->Write(o, d, n); }

 private:
  hal::Storage* inner_;
};

class MarkedUdp final : public hal::Udp {
 public:
  explicit MarkedUdp(hal::Udp* inner) : inner_(inner) {}
  Status SetGateway(const hal::UdpEndpoint& g) override { InPlatform p; return inner_->SetGateway(g); }
  Status Send(const uint8_t* d, size_t n) override {
    InPlatform p;
    ++sent;
    return inner_->Send(d, n);
  }
  Result<size_t> Receive(uint8_t* o, size_t c) override { InPlatform p; return inner_->Receive(o, c); }
  uint64_t sent = 0;

 private:
  hal::Udp* inner_;
};

class MarkedFlash final : public hal::Flash {
 public:
  explicit MarkedFlash(hal::Flash* inner) : inner_(inner) {}
  int SlotCount() const override { InPlatform p; return inner_->SlotCount(); }
  size_t SlotSize() const override { InPlatform p; return inner_->SlotSize(); }
  int RunningSlot() const override { InPlatform p; return inner_->RunningSlot(); }
  int BootSlot() const override { InPlatform p; return inner_->BootSlot(); }
  Status Erase(int slot) override { InPlatform p; return inner_->Erase(slot); }
  Status Write(int s, size_t o, const uint8_t* d, size_t n) override { InPlatform p; return inner_->Write(s, o, d, n); }
  Status Read(int s, size_t o, uint8_t* d, size_t n) const override { InPlatform p; return inner_->Read(s, o, d, n); }
  Status MarkBoot(int slot) override { InPlatform p; return inner_->MarkBoot(slot); }

 private:
  hal::Flash* inner_;
};

// BLE: the firmware's GATT handler is called through this (the central's reads and writes run
// firmware code), the transport's methods are platform code.
class MarkedBle final : public hal::BleTransport, public hal::BleGattHandler {
 public:
  explicit MarkedBle(hal::BleTransport* inner) : inner_(inner) {}
  Status Start(hal::BleGattHandler* handler) override {
    handler_ = handler;
    InPlatform p;
    return inner_->Start(this);
  }
  void Stop() override { InPlatform p; inner_->Stop(); }
  bool connected() const override { InPlatform p; return inner_->connected(); }
  Status Notify(uint16_t id, const uint8_t* d, size_t n) override { InPlatform p; return inner_->Notify(id, d, n); }
  Result<size_t> OnRead(uint16_t id, uint8_t* out, size_t capacity) override {
    InFirmware f;
    ++calls;
    return handler_->OnRead(id, out, capacity);
  }
  Status OnWrite(uint16_t id, const uint8_t* d, size_t n) override {
    InFirmware f;
    ++calls;
    return handler_->OnWrite(id, d, n);
  }
  void OnConnectionChanged(bool c) override {
    InFirmware f;
    handler_->OnConnectionChanged(c);
  }
  uint64_t calls = 0;

 private:
  hal::BleTransport* inner_;
  hal::BleGattHandler* handler_ = nullptr;
};

struct MarkedPlatform {
  explicit MarkedPlatform(sim::Board& b)
      : radio(&b.radio), clock(&b.clock), storage(&b.storage), udp(&b.udp), flash(&b.flash), ble(&b.ble) {}
  MarkedRadio radio;
  MarkedClock clock;
  MarkedStorage storage;
  MarkedUdp udp;
  MarkedFlash flash;
  MarkedBle ble;
};

TEST(SimNoHeap, SixtySecondRunAllocatesNothingInFirmware) {
  {  // the counter itself works
    InFirmware f;
    auto p = std::make_unique<int>(1);
    EXPECT_EQ(g_firmware_allocations, 1u);
  }
  g_firmware_allocations = 0;

  sim::Scenario sc = testing::ScenarioFromFile(std::string(UWB_SCENARIO_DIR) + "/paper-room.toml");
  sim::World world(sc);
  sim::SiteOptions so;
  so.gateway = true;  // the session runs too (Hello every second; no gateway answers)
  KeyPair gateway_pair;
  ASSERT_TRUE(GenerateKeyPair(&gateway_pair).ok());
  so.gateway_public_key = gateway_pair.public_key;

  std::vector<std::unique_ptr<MarkedPlatform>> platforms;
  std::vector<std::unique_ptr<Board>> boards;
  testing::RecordingObserver rec;
  uint32_t slot = 0;
  for (size_t i = 0; i < world.board_count(); ++i) {
    sim::Board& b = world.board(i);
    platforms.push_back(std::make_unique<MarkedPlatform>(b));
    BoardPlatform hw{&platforms.back()->radio, &platforms.back()->clock, &platforms.back()->storage,
                     &platforms.back()->udp, &b.io, &platforms.back()->flash, &platforms.back()->ble};
    boards.push_back(std::make_unique<Board>(hw, sim::ScenarioProvisioning(b, so)));
    const bool tag = b.role == sim::BoardRole::kTag;
    ASSERT_TRUE(boards.back()->StoreConfig(sim::ScenarioConfig(world, true, tag ? slot++ : 0)).ok());
    boards.back()->SetObserver(tag ? &rec : nullptr);
    ASSERT_TRUE(boards.back()->Boot().ok());
  }
  rec.ranges.reserve(100000);  // the observer is test code, but keep it allocation-free too
  rec.tracks.reserve(10000);
  rec.round_ms.reserve(10000);
  const uint64_t after_startup = g_firmware_allocations;
  world.RunUntil(60 * sim::kPsPerS);
  EXPECT_EQ(g_firmware_allocations - after_startup, 0u);
  EXPECT_GT(rec.tracks.size(), 550u);  // the firmware really ran: ~10 fixes/s
  EXPECT_GT(platforms.back()->udp.sent, 50u);  // and the session sent its Hellos
  // A phone reads each board's BLE config service (the firmware answers from its config and
  // provisioning) and tries a write (refused): no allocation either.
  for (size_t i = 0; i < world.board_count(); ++i) {
    sim::SimBle& central = world.board(i).ble;
    ASSERT_TRUE(central.Connect().ok()) << i;
    std::array<uint8_t, hal::kMaxGattValueBytes> buf{};
    ASSERT_TRUE(central.Read(kBleAnchorTable, buf.data(), buf.size()).ok()) << i;
    const Result<size_t> g = central.Read(kBleGateway, buf.data(), buf.size());
    ASSERT_TRUE(g.ok()) << i;
    EXPECT_FALSE(central.Write(kBleGateway, buf.data(), g.value()).ok()) << i;
    central.Disconnect();
    EXPECT_EQ(platforms[i]->ble.calls, 3u) << i;
  }
  EXPECT_EQ(g_firmware_allocations - after_startup, 0u);
  for (size_t i = 0; i < world.board_count(); ++i) {
    world.board(i).radio.SetEventSink(nullptr);
    world.board(i).clock.SetTimerSink(nullptr);
    world.board(i).clock.CancelTimer();
  }
}

}  // namespace
}  // namespace uwb
