// BLE configuration service of the boards (the paper's desktop tool edits the anchor table and the
// gateway address over BLE): the characteristic values as a portable codec, and the GATT handler
// that maps reads/writes onto a BleConfigTarget. The transport is the platform's (hal/ble.h).
//
// Characteristics (ids of hal::BleTransport), little-endian:
//   kBleAnchorTable (1)  count u8, then count x { id u16, x_mm i32, y_mm i32, z_mm i32,
//                        antenna_delay_ticks u16 } (16 bytes each; at most kMaxBleAnchors = 15 so
//                        a value fits one 244-byte ATT value). Positions in millimetres, site frame.
//   kBleGateway (2)      ipv4[4] (network order), port u16, gateway X25519 public key[32].
// Decoding is strict: exact length, ids 1..0xFFFE and unique, |coordinates| <= 10 km, port != 0.
// Pure functions / fixed-size handler, no heap. Threading: the platform's BLE callbacks context.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>

#include "core/common/status.h"
#include "core/protocol/session_keys.h"
#include "firmware/app/board_config.h"
#include "firmware/hal/ble.h"
#include "firmware/hal/udp.h"

namespace uwb {

inline constexpr uint16_t kBleAnchorTable = 1;
inline constexpr uint16_t kBleGateway = 2;
inline constexpr size_t kMaxBleAnchors = 15;
inline constexpr size_t kBleAnchorEntryBytes = 16;
inline constexpr size_t kBleGatewayBytes = 38;

struct BleAnchorTable {
  uint8_t count = 0;
  std::array<AnchorEntry, kMaxBleAnchors> anchors{};  // range_bias_m is not carried (0)
};

struct BleGatewayInfo {
  hal::UdpEndpoint endpoint;
  PublicKey public_key{};
};

Result<size_t> EncodeBleAnchorTable(const BleAnchorTable& table, std::span<uint8_t> out);
Status DecodeBleAnchorTable(std::span<const uint8_t> in, BleAnchorTable* out);
Result<size_t> EncodeBleGateway(const BleGatewayInfo& info, std::span<uint8_t> out);
Status DecodeBleGateway(std::span<const uint8_t> in, BleGatewayInfo* out);

// Where the service reads and writes the values (the board: its config and provisioning).
class BleConfigTarget {
 public:
  virtual BleAnchorTable ReadAnchors() = 0;
  virtual Status WriteAnchors(const BleAnchorTable& table) = 0;
  virtual BleGatewayInfo ReadGateway() = 0;
  virtual Status WriteGateway(const BleGatewayInfo& info) = 0;

 protected:
  ~BleConfigTarget() = default;
};

class BleConfigService final : public hal::BleGattHandler {
 public:
  explicit BleConfigService(BleConfigTarget* target) : target_(target) {}
  Result<size_t> OnRead(uint16_t id, uint8_t* out, size_t capacity) override;
  Status OnWrite(uint16_t id, const uint8_t* data, size_t len) override;
  void OnConnectionChanged(bool connected) override { connected_ = connected; }
  bool connected() const { return connected_; }

 private:
  BleConfigTarget* target_;
  bool connected_ = false;
};

}  // namespace uwb
