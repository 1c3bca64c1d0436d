#include "tests/protocol/golden_sealed.h"

#include "core/protocol/frame_codec.h"
#include "core/protocol/handshake.h"
#include "core/protocol/protocol_init.h"
#include "tests/protocol/golden_io.h"
#include "tests/protocol/golden_messages.h"

namespace uwb::golden {

std::string SealedVectorFile(Direction direction) {
  return direction == Direction::kUplink ? "sealed_uplink.txt" : "sealed_downlink.txt";
}

Entries MakeSealedVector(Direction direction, const std::vector<uint8_t>& payload) {
  if (!ProtocolInit().ok()) return {};
  KeySeed board_seed, gateway_seed;
  board_seed.fill(kBoardSeedByte);
  gateway_seed.fill(kGatewaySeedByte);
  KeyPair board, gateway;
  SessionKeys static_keys, board_keys, gateway_keys;
  HandshakeNonces nonces;
  nonces.board.fill(kBoardNonceByte);
  nonces.gateway.fill(kGatewayNonceByte);
  if (!KeyPairFromSeed(board_seed, &board).ok() || !KeyPairFromSeed(gateway_seed, &gateway).ok() ||
      !BoardSessionKeys(board, gateway.public_key, &static_keys).ok() ||
      !BoardHandshakeKeys(board, gateway.public_key, nonces, &board_keys).ok() ||
      !GatewayHandshakeKeys(gateway, board.public_key, nonces, &gateway_keys).ok()) {
    return {};
  }
  const bool up = direction == Direction::kUplink;
  const uint64_t counter = up ? kGoldenUplinkCounter : kGoldenDownlinkCounter;
  const SessionKey& key = up ? board_keys.tx : gateway_keys.tx;
  FrameSealer sealer(direction, kGoldenDeviceId, key, counter);
  std::vector<uint8_t> datagram(payload.size() + kSealOverheadBytes);
  Result<size_t> n = sealer.Seal(payload, datagram);
  if (!n.ok()) return {};
  const Nonce nonce = MakeNonce(counter, direction);
  return {
      {"board_seed", ToHex(board_seed)},
      {"board_public_key", ToHex(board.public_key)},
      {"board_fingerprint", FingerprintOf(board.public_key).data()},
      {"gateway_seed", ToHex(gateway_seed)},
      {"gateway_public_key", ToHex(gateway.public_key)},
      {"static_uplink_key", ToHex(static_keys.tx)},    // crypto_kx client tx (board)
      {"static_downlink_key", ToHex(static_keys.rx)},  // crypto_kx client rx (board)
      {"board_nonce", ToHex(nonces.board)},
      {"gateway_nonce", ToHex(nonces.gateway)},
      {"uplink_key", ToHex(board_keys.tx)},    // session: board tx == gateway rx
      {"downlink_key", ToHex(board_keys.rx)},  // session: gateway tx == board rx
      {"direction", up ? "uplink" : "downlink"},
      {"device_id", U64Hex(kGoldenDeviceId)},
      {"counter", U64Hex(counter)},
      {"header", ToHex(std::span<const uint8_t>(datagram.data(), kFrameHeaderBytes))},
      {"nonce", ToHex(nonce)},
      {"payload", ToHex(payload)},
      {"datagram", ToHex(datagram)},
  };
}

}  // namespace uwb::golden
