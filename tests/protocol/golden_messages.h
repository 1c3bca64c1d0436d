// The golden messages of the device protocol, each built twice and independently: as protoc C++
// classes (gateway side) and as nanopb structs (firmware side), with the same field values.
// tests/protocol/golden/<name>.hex holds the bytes the C++ form serialises to; golden_test.cpp checks
// that both implementations produce and read exactly those bytes. Test-only code.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "uwb/v1/device.npb.h"
#include "uwb/v1/device.pb.h"

namespace uwb::golden {

struct UplinkCase {
  std::string name;           // file stem in tests/protocol/golden/
  std::string description;    // first comment line of the file
  uwb::v1::Uplink cpp;
  uwb_v1_Uplink nano;
};

struct DownlinkCase {
  std::string name;
  std::string description;
  uwb::v1::Downlink cpp;
  uwb_v1_Downlink nano;
};

std::vector<UplinkCase> UplinkCases();
std::vector<DownlinkCase> DownlinkCases();

// Fixed inputs of the sealed golden datagrams.
inline constexpr uint64_t kGoldenDeviceId = 0xB0A4D00000C0FFEEull;
inline constexpr uint8_t kBoardSeedByte = 0xB0;    // board key seed: 32 x 0xB0
inline constexpr uint8_t kGatewaySeedByte = 0x6A;  // gateway key seed: 32 x 0x6A
inline constexpr uint8_t kBoardNonceByte = 0xB1;    // handshake board nonce: 16 x 0xB1
inline constexpr uint8_t kGatewayNonceByte = 0x6B;  // handshake gateway nonce: 16 x 0x6B
// Counter epoch 3 (third boot), message 17 of that boot; see docs/protocol.md "Counters".
inline constexpr uint64_t kGoldenUplinkCounter = (uint64_t{3} << 32) | 17;
// Downlink counters restart at 1 in every session (the keys are new): the session's 5th frame.
inline constexpr uint64_t kGoldenDownlinkCounter = 5;
// Which golden messages the sealed vectors carry.
inline constexpr const char* kSealedUplinkCase = "uplink_heartbeat";
inline constexpr const char* kSealedDownlinkCase = "downlink_command";

}  // namespace uwb::golden
