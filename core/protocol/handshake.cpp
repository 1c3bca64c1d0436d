#include "core/protocol/handshake.h"

#include <sodium.h>

#include <cstring>

#include "core/protocol/protocol_init.h"

namespace uwb {
namespace {

constexpr char kLabel[] = "uwb-rtls session v2";
constexpr size_t kLabelBytes = sizeof(kLabel) - 1;

void Mix(const SessionKey& key, const HandshakeNonces& n, SessionKey* out) {
  uint8_t msg[kLabelBytes + 2 * kHandshakeNonceBytes];
  std::memcpy(msg, kLabel, kLabelBytes);
  std::memcpy(msg + kLabelBytes, n.board.data(), kHandshakeNonceBytes);
  std::memcpy(msg + kLabelBytes + kHandshakeNonceBytes, n.gateway.data(), kHandshakeNonceBytes);
  SessionKey result{};
  crypto_generichash(result.data(), result.size(), msg, sizeof msg, key.data(), key.size());
  *out = result;
  sodium_memzero(result.data(), result.size());
}

}  // namespace

static_assert(kSessionKeyBytes >= crypto_generichash_KEYBYTES_MIN && kSessionKeyBytes <= crypto_generichash_KEYBYTES_MAX);

Status RandomNonce(HandshakeNonce* out) {
  Status init = ProtocolInit();
  if (!init.ok()) return init;
  randombytes_buf(out->data(), out->size());
  return Status::Ok();
}

void MixHandshakeNonces(const SessionKeys& in, const HandshakeNonces& nonces, SessionKeys* out) {
  SessionKeys mixed;
  Mix(in.rx, nonces, &mixed.rx);
  Mix(in.tx, nonces, &mixed.tx);
  *out = mixed;
  WipeKey(&mixed.rx);
  WipeKey(&mixed.tx);
}

namespace {

// Mixes the static keys (if `derived` says they are usable) and wipes them.
Status MixAndWipe(Status derived, SessionKeys* fixed, const HandshakeNonces& nonces, SessionKeys* out) {
  if (derived.ok()) MixHandshakeNonces(*fixed, nonces, out);
  WipeKey(&fixed->rx);
  WipeKey(&fixed->tx);
  return derived;
}

}  // namespace

Status BoardHandshakeKeys(const KeyPair& board, const PublicKey& gateway_public, const HandshakeNonces& nonces,
                          SessionKeys* out) {
  SessionKeys fixed;
  return MixAndWipe(BoardSessionKeys(board, gateway_public, &fixed), &fixed, nonces, out);
}

Status GatewayHandshakeKeys(const KeyPair& gateway, const PublicKey& board_public, const HandshakeNonces& nonces,
                            SessionKeys* out) {
  SessionKeys fixed;
  return MixAndWipe(GatewaySessionKeys(gateway, board_public, &fixed), &fixed, nonces, out);
}

bool NoncesEqual(const HandshakeNonce& a, const HandshakeNonce& b) {
  return sodium_memcmp(a.data(), b.data(), a.size()) == 0;
}

}  // namespace uwb
