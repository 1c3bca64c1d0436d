#include "core/protocol/session_keys.h"

#include <sodium.h>

#include "core/protocol/protocol_init.h"

namespace uwb {

static_assert(kPublicKeyBytes == crypto_kx_PUBLICKEYBYTES);
static_assert(kSecretKeyBytes == crypto_kx_SECRETKEYBYTES);
static_assert(kSessionKeyBytes == crypto_kx_SESSIONKEYBYTES);
static_assert(kKeySeedBytes == crypto_kx_SEEDBYTES);

Status GenerateKeyPair(KeyPair* out) {
  Status init = ProtocolInit();
  if (!init.ok()) return init;
  if (crypto_kx_keypair(out->public_key.data(), out->secret_key.data()) != 0) {
    return Status(StatusCode::kInternal, "crypto_kx_keypair failed");
  }
  return Status::Ok();
}

Status KeyPairFromSeed(const KeySeed& seed, KeyPair* out) {
  if (crypto_kx_seed_keypair(out->public_key.data(), out->secret_key.data(), seed.data()) != 0) {
    return Status(StatusCode::kInternal, "crypto_kx_seed_keypair failed");
  }
  return Status::Ok();
}

Status BoardSessionKeys(const KeyPair& board, const PublicKey& gateway_public, SessionKeys* out) {
  if (crypto_kx_client_session_keys(out->rx.data(), out->tx.data(), board.public_key.data(),
                                    board.secret_key.data(), gateway_public.data()) != 0) {
    return Status(StatusCode::kInvalidArgument, "gateway public key not acceptable");
  }
  return Status::Ok();
}

Status GatewaySessionKeys(const KeyPair& gateway, const PublicKey& board_public, SessionKeys* out) {
  if (crypto_kx_server_session_keys(out->rx.data(), out->tx.data(), gateway.public_key.data(),
                                    gateway.secret_key.data(), board_public.data()) != 0) {
    return Status(StatusCode::kInvalidArgument, "board public key not acceptable");
  }
  return Status::Ok();
}

KeyFingerprint FingerprintOf(const PublicKey& public_key) {
  uint8_t hash[32];
  crypto_generichash(hash, sizeof(hash), public_key.data(), public_key.size(), nullptr, 0);
  static constexpr char kHex[] = "0123456789abcdef";
  KeyFingerprint out{};
  for (size_t i = 0; i < 8; ++i) {
    out[2 * i] = kHex[hash[i] >> 4];
    out[2 * i + 1] = kHex[hash[i] & 0x0F];
  }
  out[16] = '\0';
  return out;
}

void WipeKey(std::array<uint8_t, 32>* key) { sodium_memzero(key->data(), key->size()); }

}  // namespace uwb
