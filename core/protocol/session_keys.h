// Session keys of the device protocol: X25519 key pairs and libsodium crypto_kx key exchange.
//
// Every board has a long-term X25519 key pair (generated on first boot and kept in flash) and knows the
// gateway's public key (pinned at provisioning). The gateway learns the board's public key from its
// Hello and an operator approves it by fingerprint. Both sides then derive the same pair of 32-byte
// session keys without any message exchange:
//   board   = crypto_kx "client": BoardSessionKeys(board_pair, gateway_public)
//   gateway = crypto_kx "server": GatewaySessionKeys(gateway_pair, board_public)
//   board.tx == gateway.rx (uplink key), board.rx == gateway.tx (downlink key).
// The keys are the same every time for the same two key pairs, so nonce uniqueness rests on the
// message counter never repeating (see docs/protocol.md, "Counters").
//
// Requires ProtocolInit(). Values only; no heap; thread-safe. Secret keys are plain arrays: wipe
// them with WipeKey() when done if the platform keeps memory around.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>

#include "core/common/status.h"

namespace uwb {

inline constexpr size_t kPublicKeyBytes = 32;
inline constexpr size_t kSecretKeyBytes = 32;
inline constexpr size_t kSessionKeyBytes = 32;
inline constexpr size_t kKeySeedBytes = 32;

using PublicKey = std::array<uint8_t, kPublicKeyBytes>;
using SecretKey = std::array<uint8_t, kSecretKeyBytes>;
using SessionKey = std::array<uint8_t, kSessionKeyBytes>;
using KeySeed = std::array<uint8_t, kKeySeedBytes>;

struct KeyPair {
  PublicKey public_key{};
  SecretKey secret_key{};
};

// Session keys of one side: `rx` opens what the peer sends, `tx` seals what this side sends.
struct SessionKeys {
  SessionKey rx{};
  SessionKey tx{};
};

// A fresh random key pair. kInternal if libsodium cannot initialise.
Status GenerateKeyPair(KeyPair* out);

// The key pair deterministically derived from `seed` (crypto_kx_seed_keypair); for tests, golden
// vectors and boards that keep a seed instead of a key pair.
Status KeyPairFromSeed(const KeySeed& seed, KeyPair* out);

// Board side (crypto_kx_client_session_keys). kInvalidArgument if the gateway's public key is not
// acceptable (e.g. a low-order point).
Status BoardSessionKeys(const KeyPair& board, const PublicKey& gateway_public, SessionKeys* out);

// Gateway side (crypto_kx_server_session_keys). kInvalidArgument if the board's public key is not
// acceptable.
Status GatewaySessionKeys(const KeyPair& gateway, const PublicKey& board_public, SessionKeys* out);

// Fingerprint shown in the enrollment UI and on the board's console: the first 8 bytes of
// BLAKE2b-256(public key) as 16 lower-case hex digits plus a terminating NUL.
using KeyFingerprint = std::array<char, 17>;
KeyFingerprint FingerprintOf(const PublicKey& public_key);

// Overwrites the key with zeros in a way the compiler does not optimise away.
void WipeKey(std::array<uint8_t, 32>* key);

}  // namespace uwb
