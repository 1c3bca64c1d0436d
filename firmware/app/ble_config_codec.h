// BLE configuration service of the boards (the paper's desktop tool edits the anchor table and the
// gateway address over BLE): the characteristic values as a portable codec, and the GATT handler
// that maps reads/writes onto a BleConfigTarget. The transport is the platform's (hal/ble.h).
//
// Characteristics (ids of hal::BleTransport), little-endian:
//   kBleAnchorTable (1)  count u8, then count x { id u16, x_mm i32, y_mm i32, z_mm i32,
//                        antenna_delay_ticks u16 } (16 bytes each; at most kMaxBleAnchors = 15 so
//                        a value fits one 244-byte ATT value). Positions in millimetres, site frame.
//   kBleGateway (2)      ipv4[4] (network order), port u16, gateway X25519 public key[32].
// Provisioning (the serial console's records over BLE; docs/protocol.md "BLE GATT provisioning"):
//   kBleWifi (3)         write: ssid_len u8 (1..32), ssid, password_len u8 (0..64), password;
//                        read: ssid_len u8, ssid, password_set u8 (the password is never read).
//   kBleReleaseKeys (4)  count u8 (0..2), count x Ed25519 public key[32] (valid, distinct).
//   kBleIdentity (5)     read only: device_id u64, hardware_revision u16, flags u8 (bit 0 identity
//                        key present, bit 1 provisioning window open, bit 2 changes staged),
//                        identity X25519 public key[32] (zero without one) = 43 bytes.
//   kBleCommit (6)       write u8: 1 commit the staged values, 0 discard them; read: u8 staged
//                        mask (bit 0 gateway, bit 1 Wi-Fi, bit 2 release keys).
// Write-then-commit: writes to 2, 3, 4 are checked, then staged in the service (reads of them
// return the staged value); kBleCommit 1 hands them to the target together (it persists them and
// restarts to apply), 0 or a disconnect drops them. Provisioning writes are refused
// (kFailedPrecondition, the platform answers ATT "Insufficient Authorization") unless the
// target's provisioning window is open (the Board: while it has no gateway key, i.e. factory-new);
// the platform's GATT table requires an encrypted, authenticated link (LE Secure Connections)
// for every write.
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
inline constexpr uint16_t kBleWifi = 3;
inline constexpr uint16_t kBleReleaseKeys = 4;
inline constexpr uint16_t kBleIdentity = 5;
inline constexpr uint16_t kBleCommit = 6;
inline constexpr size_t kBleIdentityBytes = 43;
inline constexpr size_t kBleMaxReleaseKeys = 2;
inline constexpr size_t kBleMaxSsidBytes = 32;
inline constexpr size_t kBleMaxPasswordBytes = 64;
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

struct BleWifi {
  uint8_t ssid_len = 0;
  std::array<char, kBleMaxSsidBytes> ssid{};
  uint8_t password_len = 0;
  std::array<char, kBleMaxPasswordBytes> password{};  // written only; reads carry password_set
  bool password_set = false;
};

struct BleReleaseKeys {
  uint8_t count = 0;
  std::array<std::array<uint8_t, 32>, kBleMaxReleaseKeys> keys{};  // Ed25519 public keys
};

struct BleIdentity {
  uint64_t device_id = 0;
  uint16_t hardware_revision = 0;
  bool has_key = false;
  bool window_open = false;
  bool staged = false;
  PublicKey key{};  // the board's identity (X25519) public key; never its secret
};

// What the target reports (reads, and the base of the staged values).
struct BleProvisioningState {
  BleWifi wifi;  // ssid and password_set
  BleReleaseKeys release_keys;
  BleIdentity identity;  // `staged` is filled by the service
};

// What a commit hands over: only the values written since the last commit or discard.
struct BleProvisioningEdit {
  bool has_gateway = false, has_wifi = false, has_release_keys = false;
  BleGatewayInfo gateway;
  BleWifi wifi;
  BleReleaseKeys release_keys;
};

Result<size_t> EncodeBleAnchorTable(const BleAnchorTable& table, std::span<uint8_t> out);
Status DecodeBleAnchorTable(std::span<const uint8_t> in, BleAnchorTable* out);
Result<size_t> EncodeBleGateway(const BleGatewayInfo& info, std::span<uint8_t> out);
Status DecodeBleGateway(std::span<const uint8_t> in, BleGatewayInfo* out);
// Reads carry the ssid and password_set, not the password.
Result<size_t> EncodeBleWifiRead(const BleWifi& wifi, std::span<uint8_t> out);
// A written value (with the password); kInvalidArgument naming the field.
Status DecodeBleWifiWrite(std::span<const uint8_t> in, BleWifi* out);
Result<size_t> EncodeBleReleaseKeys(const BleReleaseKeys& keys, std::span<uint8_t> out);
// Also refuses a key that is not a valid Ed25519 point (or of small order) and duplicates.
Status DecodeBleReleaseKeys(std::span<const uint8_t> in, BleReleaseKeys* out);
Result<size_t> EncodeBleIdentity(const BleIdentity& identity, std::span<uint8_t> out);
Status DecodeBleIdentity(std::span<const uint8_t> in, BleIdentity* out);

// The platform's provisioning record behind the BLE service (ESP32: the NVS record the serial
// console edits too). Called on the firmware's context.
class BleProvisioningStore {
 public:
  virtual BleWifi ReadWifi() = 0;  // ssid and password_set
  // Writes `edit` over the stored record (all of it or nothing); the platform restarts the board
  // soon after to apply it.
  virtual Status Commit(const BleProvisioningEdit& edit) = 0;

 protected:
  ~BleProvisioningStore() = default;
};

// Where the service reads and writes the values (the board: its config and provisioning).
class BleConfigTarget {
 public:
  virtual BleAnchorTable ReadAnchors() = 0;
  virtual Status WriteAnchors(const BleAnchorTable& table) = 0;
  virtual BleGatewayInfo ReadGateway() = 0;
  virtual BleProvisioningState ReadProvisioning() = 0;
  // Persists `edit` over the stored provisioning and arranges the restart that applies it; an
  // error leaves everything as it was (the service keeps the staged values).
  virtual Status CommitProvisioning(const BleProvisioningEdit& edit) = 0;

 protected:
  ~BleConfigTarget() = default;
};

class BleConfigService final : public hal::BleGattHandler {
 public:
  explicit BleConfigService(BleConfigTarget* target) : target_(target) {}
  Result<size_t> OnRead(uint16_t id, uint8_t* out, size_t capacity) override;
  Status OnWrite(uint16_t id, const uint8_t* data, size_t len) override;
  // A disconnect drops the staged values.
  void OnConnectionChanged(bool connected) override {
    connected_ = connected;
    edit_ = BleProvisioningEdit{};
  }
  bool connected() const { return connected_; }
  const BleProvisioningEdit& staged() const { return edit_; }

 private:
  Status StageWrite(uint16_t id, std::span<const uint8_t> in);

  BleConfigTarget* target_;
  bool connected_ = false;
  BleProvisioningEdit edit_;
};

}  // namespace uwb
