#include "core/protocol/frame_seal.h"

#include <sodium.h>

#include <cstring>

namespace uwb {

static_assert(kNonceBytes == crypto_aead_chacha20poly1305_ietf_NPUBBYTES);
static_assert(kAeadTagBytes == crypto_aead_chacha20poly1305_ietf_ABYTES);
static_assert(kSessionKeyBytes == crypto_aead_chacha20poly1305_ietf_KEYBYTES);

Nonce MakeNonce(uint64_t counter, Direction direction) {
  Nonce nonce{};
  for (size_t i = 0; i < 8; ++i) nonce[i] = static_cast<uint8_t>(counter >> (8 * i));
  nonce[8] = direction == Direction::kDownlink ? 0x01 : 0x00;
  return nonce;
}

Result<size_t> SealFrame(const FrameHeader& header, std::span<const uint8_t> payload,
                         const SessionKey& key, std::span<uint8_t> out) {
  if (!header.sealed() || header.hello()) {
    return Status(StatusCode::kInvalidArgument, "seal: header must be sealed and not hello");
  }
  const size_t total = payload.size() + kSealOverheadBytes;
  if (out.size() < total) return Status(StatusCode::kResourceExhausted, "seal: output too small");

  Status st = EncodeFrameHeader(header, out);
  if (!st.ok()) return st;
  const Nonce nonce = MakeNonce(header.counter, header.direction());
  unsigned long long written = 0;
  crypto_aead_chacha20poly1305_ietf_encrypt(out.data() + kFrameHeaderBytes, &written, payload.data(),
                                            payload.size(), out.data(), kFrameHeaderBytes, nullptr,
                                            nonce.data(), key.data());
  return static_cast<size_t>(written) + kFrameHeaderBytes;
}

Result<size_t> OpenFrame(std::span<const uint8_t> frame, const SessionKey& key,
                         std::span<uint8_t> plaintext_out) {
  if (frame.size() < kSealOverheadBytes) {
    return Status(StatusCode::kInvalidArgument, "open: frame too short");
  }
  FrameHeader header;
  if (ParseFrameHeader(frame, &header) != HeaderError::kNone) {
    return Status(StatusCode::kInvalidArgument, "open: bad header");
  }
  if (!header.sealed()) return Status(StatusCode::kInvalidArgument, "open: frame not sealed");
  const size_t plain = frame.size() - kSealOverheadBytes;
  if (plaintext_out.size() < plain) {
    return Status(StatusCode::kResourceExhausted, "open: output too small");
  }
  const Nonce nonce = MakeNonce(header.counter, header.direction());
  unsigned long long written = 0;
  if (crypto_aead_chacha20poly1305_ietf_decrypt(
          plaintext_out.data(), &written, nullptr, frame.data() + kFrameHeaderBytes,
          frame.size() - kFrameHeaderBytes, frame.data(), kFrameHeaderBytes, nonce.data(),
          key.data()) != 0) {
    if (plain > 0) std::memset(plaintext_out.data(), 0, plain);
    return Status(StatusCode::kUnauthenticated, "open: authentication failed");
  }
  return static_cast<size_t>(written);
}

}  // namespace uwb
