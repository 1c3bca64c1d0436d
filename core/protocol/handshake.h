// Session handshake of the device protocol (docs/protocol.md, "Session handshake").
//
// Session keys are fresh for every session: both ends mix the static crypto_kx keys of the two
// long-term key pairs (session_keys.h) with a random nonce from each side:
//
//   board   -> gateway  Hello      (unsealed)  board_nonce (16 random bytes, new for every Hello)
//   gateway -> board    Challenge  (unsealed)  board_nonce echoed, gateway_nonce (16 random bytes)
//   board   -> gateway  proof      (sealed with the new uplink key; carries the Hello again)
//   gateway -> board    Welcome    (sealed with the new downlink key)
//
//   key(direction) = BLAKE2b-256(key = static kx key of that direction,
//                                message = "uwb-rtls session v2" || board_nonce || gateway_nonce)
//
// Only a holder of the board's secret key (or the gateway's) can compute the static kx keys, so a
// frame that opens under the derived key proves possession of the key, and the gateway's fresh nonce
// proves that the proof is not a replay. Because the gateway draws a new nonce for every session, a
// (key, nonce) pair cannot repeat even if every counter restarts at 1: nothing the gateway keeps on
// disk takes part in nonce uniqueness.
//
// Requires ProtocolInit(). Values only; no heap; no I/O; thread-safe.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>

#include "core/common/status.h"
#include "core/protocol/session_keys.h"

namespace uwb {

inline constexpr size_t kHandshakeNonceBytes = 16;
using HandshakeNonce = std::array<uint8_t, kHandshakeNonceBytes>;

// Fills `out` from the platform's cryptographic random source (libsodium randombytes_buf).
// kInternal if libsodium cannot initialise.
Status RandomNonce(HandshakeNonce* out);

// The nonces of one handshake.
struct HandshakeNonces {
  HandshakeNonce board{};
  HandshakeNonce gateway{};
};

// Session keys for one session. Board side: `board` key pair, pinned gateway public key.
// kInvalidArgument if the peer's public key is not acceptable (low-order point).
Status BoardHandshakeKeys(const KeyPair& board, const PublicKey& gateway_public, const HandshakeNonces& nonces,
                          SessionKeys* out);
// Gateway side: `gateway` key pair, the board's public key from its Hello.
Status GatewayHandshakeKeys(const KeyPair& gateway, const PublicKey& board_public, const HandshakeNonces& nonces,
                            SessionKeys* out);

// Mixes static keys with the nonces (the second half of both functions above; exposed for the golden
// vectors). `in` and `out` may be the same object.
void MixHandshakeNonces(const SessionKeys& in, const HandshakeNonces& nonces, SessionKeys* out);

// Constant-time equality of two nonces.
bool NoncesEqual(const HandshakeNonce& a, const HandshakeNonce& b);

// Frames that may answer an unauthenticated datagram (a Challenge) must never be larger than it, so
// the gateway cannot be used to amplify traffic towards a spoofed address.
inline constexpr bool AnswerAllowed(size_t answer_bytes, size_t cause_bytes) { return answer_bytes <= cause_bytes; }

}  // namespace uwb
