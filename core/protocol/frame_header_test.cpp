#include "core/protocol/frame_header.h"

#include <gtest/gtest.h>

#include <array>
#include <cstdint>
#include <vector>

namespace uwb {
namespace {

FrameHeader Sample() {
  FrameHeader h;
  h.flags = kFlagSealed | kFlagDownlink;
  h.device_id = 0x0123456789ABCDEFull;
  h.counter = 0xFEDCBA9876543210ull;
  return h;
}

TEST(FrameHeader, EncodesLittleEndianLayout) {
  std::array<uint8_t, kFrameHeaderBytes> buf{};
  ASSERT_TRUE(EncodeFrameHeader(Sample(), buf).ok());
  const std::array<uint8_t, kFrameHeaderBytes> expected = {
      0x55, 0x57, 0x02, 0x03,                          // "UW", version 2, sealed|downlink
      0xEF, 0xCD, 0xAB, 0x89, 0x67, 0x45, 0x23, 0x01,  // device id LE
      0x10, 0x32, 0x54, 0x76, 0x98, 0xBA, 0xDC, 0xFE,  // counter LE
  };
  EXPECT_EQ(buf, expected);
}

TEST(FrameHeader, RoundTripsExtremeValues) {
  for (uint64_t v : {uint64_t{0}, uint64_t{1}, uint64_t{0x80}, UINT64_MAX, UINT64_MAX - 1}) {
    for (uint8_t flags : {uint8_t{0}, uint8_t{0xFF}, kFlagHello}) {
      FrameHeader h;
      h.flags = flags;
      h.device_id = v;
      h.counter = ~v;
      std::array<uint8_t, kFrameHeaderBytes> buf{};
      ASSERT_TRUE(EncodeFrameHeader(h, buf).ok());
      FrameHeader back;
      ASSERT_TRUE(DecodeFrameHeader(buf, &back).ok());
      EXPECT_EQ(back, h);
      EXPECT_EQ(back.sealed(), (flags & kFlagSealed) != 0);
      EXPECT_EQ(back.hello(), (flags & kFlagHello) != 0);
    }
  }
}

TEST(FrameHeader, DecodesFromLongerBufferIgnoringPayload) {
  std::vector<uint8_t> buf(64, 0xAA);
  ASSERT_TRUE(EncodeFrameHeader(Sample(), buf).ok());
  FrameHeader back;
  ASSERT_TRUE(DecodeFrameHeader(buf, &back).ok());
  EXPECT_EQ(back, Sample());
  EXPECT_EQ(back.direction(), Direction::kDownlink);
}

TEST(FrameHeader, EncodeRejectsShortOutput) {
  std::array<uint8_t, kFrameHeaderBytes - 1> buf{};
  EXPECT_EQ(EncodeFrameHeader(Sample(), buf).code(), StatusCode::kResourceExhausted);
}

TEST(FrameHeader, EveryTruncationIsTruncated) {
  std::array<uint8_t, kFrameHeaderBytes> buf{};
  ASSERT_TRUE(EncodeFrameHeader(Sample(), buf).ok());
  for (size_t n = 0; n < kFrameHeaderBytes; ++n) {
    FrameHeader out;
    out.device_id = 77;
    EXPECT_EQ(ParseFrameHeader(std::span<const uint8_t>(buf.data(), n), &out),
              HeaderError::kTruncated)
        << n;
    EXPECT_EQ(out.device_id, 77u) << "header written on failure";
    EXPECT_EQ(DecodeFrameHeader(std::span<const uint8_t>(buf.data(), n), &out).code(),
              StatusCode::kInvalidArgument);
  }
}

TEST(FrameHeader, BadMagicInEitherByte) {
  std::array<uint8_t, kFrameHeaderBytes> buf{};
  ASSERT_TRUE(EncodeFrameHeader(Sample(), buf).ok());
  for (size_t i : {size_t{0}, size_t{1}}) {
    auto bad = buf;
    bad[i] ^= 0x20;  // "uW" / "Uw"
    FrameHeader out;
    EXPECT_EQ(ParseFrameHeader(bad, &out), HeaderError::kBadMagic);
    EXPECT_EQ(DecodeFrameHeader(bad, &out).code(), StatusCode::kInvalidArgument);
  }
}

TEST(FrameHeader, UnsupportedVersions) {
  std::array<uint8_t, kFrameHeaderBytes> buf{};
  ASSERT_TRUE(EncodeFrameHeader(Sample(), buf).ok());
  for (int v : {0, 1, 3, 0x7F, 0xFF}) {
    auto bad = buf;
    bad[2] = static_cast<uint8_t>(v);
    FrameHeader out;
    EXPECT_EQ(ParseFrameHeader(bad, &out), HeaderError::kBadVersion) << v;
    EXPECT_EQ(DecodeFrameHeader(bad, &out).code(), StatusCode::kOutOfRange);
  }
}

TEST(FrameHeader, MagicCheckedBeforeVersion) {
  std::array<uint8_t, kFrameHeaderBytes> buf{};
  buf[2] = 9;
  FrameHeader out;
  EXPECT_EQ(ParseFrameHeader(buf, &out), HeaderError::kBadMagic);
}

}  // namespace
}  // namespace uwb
