#include "core/protocol/frame_seal.h"

#include <gtest/gtest.h>

#include <cstdint>
#include <vector>

#include "core/protocol/protocol_init.h"

namespace uwb {
namespace {

SessionKey Key(uint8_t b) {
  SessionKey k;
  for (size_t i = 0; i < k.size(); ++i) k[i] = static_cast<uint8_t>(b + i);
  return k;
}

FrameHeader Header(Direction dir, uint64_t counter) {
  FrameHeader h;
  h.flags = kFlagSealed | (dir == Direction::kDownlink ? kFlagDownlink : 0);
  h.device_id = 0x1122334455667788ull;
  h.counter = counter;
  return h;
}

std::vector<uint8_t> Payload(size_t n) {
  std::vector<uint8_t> p(n);
  for (size_t i = 0; i < n; ++i) p[i] = static_cast<uint8_t>(i * 7 + 3);
  return p;
}

class FrameSealTest : public ::testing::Test {
 protected:
  void SetUp() override { ASSERT_TRUE(ProtocolInit().ok()); }

  std::vector<uint8_t> Seal(const FrameHeader& h, const std::vector<uint8_t>& payload,
                            const SessionKey& key) {
    std::vector<uint8_t> out(payload.size() + kSealOverheadBytes);
    Result<size_t> n = SealFrame(h, payload, key, out);
    EXPECT_TRUE(n.ok()) << n.status().message();
    EXPECT_EQ(n.value(), out.size());
    return out;
  }
};

TEST_F(FrameSealTest, NonceLayout) {
  const Nonce up = MakeNonce(0x0102030405060708ull, Direction::kUplink);
  const Nonce down = MakeNonce(0x0102030405060708ull, Direction::kDownlink);
  const Nonce expected_up = {8, 7, 6, 5, 4, 3, 2, 1, 0, 0, 0, 0};
  const Nonce expected_down = {8, 7, 6, 5, 4, 3, 2, 1, 1, 0, 0, 0};
  EXPECT_EQ(up, expected_up);
  EXPECT_EQ(down, expected_down);
}

TEST_F(FrameSealTest, RoundTripVariousSizes) {
  for (size_t n : {size_t{0}, size_t{1}, size_t{63}, size_t{64}, size_t{65}, kMaxSealedPayloadBytes}) {
    const auto payload = Payload(n);
    const auto frame = Seal(Header(Direction::kUplink, 42 + n), payload, Key(1));
    // The header is in clear at the front and the ciphertext differs from the plaintext.
    FrameHeader parsed;
    ASSERT_TRUE(DecodeFrameHeader(frame, &parsed).ok());
    EXPECT_EQ(parsed, Header(Direction::kUplink, 42 + n));
    if (n >= 16) {
      EXPECT_NE(std::vector<uint8_t>(frame.begin() + kFrameHeaderBytes,
                                     frame.begin() + kFrameHeaderBytes + n),
                payload);
    }
    std::vector<uint8_t> plain(n + 1, 0xEE);
    Result<size_t> got = OpenFrame(frame, Key(1), plain);
    ASSERT_TRUE(got.ok()) << got.status().message();
    ASSERT_EQ(got.value(), n);
    EXPECT_EQ(std::vector<uint8_t>(plain.begin(), plain.begin() + n), payload);
  }
}

TEST_F(FrameSealTest, SealAndOpenInPlace) {
  const auto payload = Payload(100);
  std::vector<uint8_t> buf(payload.size() + kSealOverheadBytes);
  std::copy(payload.begin(), payload.end(), buf.begin() + kFrameHeaderBytes);
  std::span<const uint8_t> in(buf.data() + kFrameHeaderBytes, payload.size());
  ASSERT_TRUE(SealFrame(Header(Direction::kDownlink, 5), in, Key(2), buf).ok());
  std::span<uint8_t> plain(buf.data() + kFrameHeaderBytes, buf.size() - kFrameHeaderBytes);
  Result<size_t> got = OpenFrame(buf, Key(2), plain);
  ASSERT_TRUE(got.ok());
  EXPECT_TRUE(std::equal(payload.begin(), payload.end(), buf.begin() + kFrameHeaderBytes));
}

TEST_F(FrameSealTest, TamperingAnyBitOfAnyByteIsRejected) {
  const auto payload = Payload(40);
  const auto frame = Seal(Header(Direction::kUplink, 7), payload, Key(3));
  std::vector<uint8_t> plain(payload.size());
  for (size_t i = 0; i < frame.size(); ++i) {  // header, ciphertext and tag
    for (int bit = 0; bit < 8; ++bit) {
      auto bad = frame;
      bad[i] ^= static_cast<uint8_t>(1u << bit);
      Result<size_t> got = OpenFrame(bad, Key(3), plain);
      ASSERT_FALSE(got.ok()) << "byte " << i << " bit " << bit;
      // A header that no longer parses is kInvalidArgument; everything else fails the tag.
      const bool header_breaks = i < 3 || (i == 3 && bit == 0);
      EXPECT_EQ(got.status().code(),
                header_breaks ? StatusCode::kInvalidArgument : StatusCode::kUnauthenticated)
          << "byte " << i << " bit " << bit;
    }
  }
}

TEST_F(FrameSealTest, FailedOpenLeavesNoPlaintext) {
  const auto payload = Payload(32);
  auto frame = Seal(Header(Direction::kUplink, 8), payload, Key(3));
  frame.back() ^= 1;
  std::vector<uint8_t> plain(payload.size(), 0xEE);
  EXPECT_EQ(OpenFrame(frame, Key(3), plain).status().code(), StatusCode::kUnauthenticated);
  EXPECT_EQ(plain, std::vector<uint8_t>(payload.size(), 0));
}

TEST_F(FrameSealTest, TruncatedOrExtendedFramesAreRejected) {
  const auto frame = Seal(Header(Direction::kUplink, 9), Payload(30), Key(4));
  std::vector<uint8_t> plain(64);
  for (size_t n = 0; n < frame.size(); ++n) {
    std::span<const uint8_t> cut(frame.data(), n);
    EXPECT_FALSE(OpenFrame(cut, Key(4), plain).ok()) << n;
  }
  auto longer = frame;
  longer.push_back(0);
  EXPECT_EQ(OpenFrame(longer, Key(4), plain).status().code(), StatusCode::kUnauthenticated);
}

TEST_F(FrameSealTest, WrongKeyIsRejected) {
  const auto frame = Seal(Header(Direction::kUplink, 10), Payload(20), Key(5));
  std::vector<uint8_t> plain(20);
  SessionKey other = Key(5);
  other[31] ^= 0x80;
  EXPECT_EQ(OpenFrame(frame, other, plain).status().code(), StatusCode::kUnauthenticated);
}

TEST_F(FrameSealTest, DirectionsAreSeparateEvenUnderOneKey) {
  // Same key, counter, device and payload: the two directions give different ciphertexts, and a
  // frame relabelled to the other direction does not open.
  const auto payload = Payload(48);
  const auto up = Seal(Header(Direction::kUplink, 11), payload, Key(6));
  const auto down = Seal(Header(Direction::kDownlink, 11), payload, Key(6));
  EXPECT_NE(std::vector<uint8_t>(up.begin() + kFrameHeaderBytes, up.end()),
            std::vector<uint8_t>(down.begin() + kFrameHeaderBytes, down.end()));
  auto relabelled = up;
  relabelled[3] |= kFlagDownlink;
  std::vector<uint8_t> plain(payload.size());
  EXPECT_EQ(OpenFrame(relabelled, Key(6), plain).status().code(), StatusCode::kUnauthenticated);
  // Even with the relabelled header authenticated (sealed as downlink), the uplink ciphertext fails.
  auto spliced = down;
  std::copy(up.begin() + kFrameHeaderBytes, up.end(), spliced.begin() + kFrameHeaderBytes);
  EXPECT_EQ(OpenFrame(spliced, Key(6), plain).status().code(), StatusCode::kUnauthenticated);
}

TEST_F(FrameSealTest, SealRejectsBadArguments) {
  const auto payload = Payload(10);
  std::vector<uint8_t> out(payload.size() + kSealOverheadBytes);
  FrameHeader unsealed = Header(Direction::kUplink, 1);
  unsealed.flags = 0;
  EXPECT_EQ(SealFrame(unsealed, payload, Key(1), out).status().code(), StatusCode::kInvalidArgument);
  FrameHeader hello = Header(Direction::kUplink, 1);
  hello.flags |= kFlagHello;
  EXPECT_EQ(SealFrame(hello, payload, Key(1), out).status().code(), StatusCode::kInvalidArgument);
  std::vector<uint8_t> small(out.size() - 1);
  EXPECT_EQ(SealFrame(Header(Direction::kUplink, 1), payload, Key(1), small).status().code(),
            StatusCode::kResourceExhausted);
  const auto frame = Seal(Header(Direction::kUplink, 1), payload, Key(1));
  std::vector<uint8_t> small_plain(payload.size() - 1);
  EXPECT_EQ(OpenFrame(frame, Key(1), small_plain).status().code(), StatusCode::kResourceExhausted);
}

}  // namespace
}  // namespace uwb
