#include "core/ota/firmware_image.h"

#include <gtest/gtest.h>

#include <cstring>
#include <string>
#include <vector>

#include "core/protocol/protocol_init.h"

namespace uwb::ota {
namespace {

class FirmwareImageTest : public ::testing::Test {
 protected:
  void SetUp() override {
    ASSERT_TRUE(ProtocolInit().ok());
    ASSERT_TRUE(GenerateReleaseKey(&pk_, &sk_).ok());
    payload_.resize(5000);
    for (size_t i = 0; i < payload_.size(); ++i) payload_[i] = static_cast<uint8_t>(i * 7 + 3);
    ImagePayloadHasher hasher;
    hasher.Update(payload_);
    header_.hardware_revision = 3;
    header_.security_version = 7;
    header_.version = {1, 4, 2};
    header_.payload_size = static_cast<uint32_t>(payload_.size());
    header_.payload_sha256 = hasher.Finish();
    ASSERT_TRUE(SignImageHeader(&header_, sk_).ok());
  }

  ReleasePublicKey pk_{};
  ReleaseSecretKey sk_{};
  std::vector<uint8_t> payload_;
  ImageHeader header_;
};

TEST_F(FirmwareImageTest, EncodeDecodeRoundTripsEveryField) {
  const HeaderBytes bytes = EncodeImageHeader(header_);
  EXPECT_EQ(bytes[0], 'U');
  EXPECT_EQ(bytes[1], 'W');
  EXPECT_EQ(bytes[2], 'B');
  EXPECT_EQ(bytes[3], 'I');
  auto decoded = DecodeImageHeader(bytes);
  ASSERT_TRUE(decoded.ok()) << decoded.status().message();
  EXPECT_EQ(decoded->hardware_revision, 3);
  EXPECT_EQ(decoded->security_version, 7u);
  EXPECT_EQ(CompareVersions(decoded->version, {1, 4, 2}), 0);
  EXPECT_EQ(decoded->payload_size, payload_.size());
  EXPECT_EQ(decoded->payload_sha256, header_.payload_sha256);
  EXPECT_EQ(decoded->signer_key_id, ReleaseKeyId(pk_));
  EXPECT_EQ(decoded->signature, header_.signature);
  EXPECT_TRUE(VerifyImageHeader(*decoded, std::span(&pk_, 1)).ok());
}

TEST_F(FirmwareImageTest, HasherIsIndependentOfChunking) {
  ImagePayloadHasher hasher;
  for (size_t off = 0; off < payload_.size(); off += 333) {
    const size_t n = std::min<size_t>(333, payload_.size() - off);
    hasher.Update(std::span(payload_).subspan(off, n));
  }
  EXPECT_EQ(hasher.Finish(), header_.payload_sha256);
  hasher.Reset();
  hasher.Update(std::span(payload_).first(10));
  EXPECT_NE(hasher.Finish(), header_.payload_sha256);
}

TEST_F(FirmwareImageTest, EveryFlippedSignedByteBreaksTheSignature) {
  const HeaderBytes good = EncodeImageHeader(header_);
  for (size_t i = 0; i < kImageHeaderBytes; ++i) {
    if (i >= 60 && i < 68) continue;  // the key id selects the key; flipping it gives kNotFound
    HeaderBytes bad = good;
    bad[i] ^= 0x01;
    auto decoded = DecodeImageHeader(bad);
    if (!decoded.ok()) {
      EXPECT_EQ(decoded.status().code(), StatusCode::kDataLoss) << "byte " << i;
      continue;
    }
    EXPECT_EQ(VerifyImageHeader(*decoded, std::span(&pk_, 1)).code(), StatusCode::kUnauthenticated)
        << "byte " << i;
  }
}

TEST_F(FirmwareImageTest, UntrustedSignerIsNotFound) {
  ReleasePublicKey other_pk{};
  ReleaseSecretKey other_sk{};
  ASSERT_TRUE(GenerateReleaseKey(&other_pk, &other_sk).ok());
  EXPECT_EQ(VerifyImageHeader(header_, std::span(&other_pk, 1)).code(), StatusCode::kNotFound);
  const ReleasePublicKey both[2] = {other_pk, pk_};
  EXPECT_TRUE(VerifyImageHeader(header_, both).ok());
  EXPECT_EQ(ReleasePublicKeyOf(sk_), pk_);
}

TEST_F(FirmwareImageTest, CheckNamesHardwareSignatureAndAntiRollback) {
  const std::span<const ReleasePublicKey> keys(&pk_, 1);
  EXPECT_TRUE(CheckImageHeader(header_, {3, 7}, keys).ok());
  const Status hw = CheckImageHeader(header_, {4, 0}, keys);
  EXPECT_EQ(hw.code(), StatusCode::kFailedPrecondition);
  EXPECT_NE(std::string(hw.message()).find("hardware revision"), std::string::npos);
  const Status rollback = CheckImageHeader(header_, {3, 8}, keys);
  EXPECT_EQ(rollback.code(), StatusCode::kOutOfRange);
  EXPECT_NE(std::string(rollback.message()).find("anti-rollback"), std::string::npos);
  ImageHeader forged = header_;
  forged.security_version = 99;  // raising the security version without re-signing
  EXPECT_EQ(CheckImageHeader(forged, {3, 0}, keys).code(), StatusCode::kUnauthenticated);
}

TEST_F(FirmwareImageTest, MalformedHeadersNameTheField) {
  HeaderBytes bytes = EncodeImageHeader(header_);
  EXPECT_EQ(DecodeImageHeader(std::span(bytes).first(100)).status().code(),
            StatusCode::kInvalidArgument);
  HeaderBytes bad_magic = bytes;
  bad_magic[0] = 'X';
  EXPECT_NE(std::string(DecodeImageHeader(bad_magic).status().message()).find("magic"),
            std::string::npos);
  HeaderBytes bad_version = bytes;
  bad_version[4] = 2;
  EXPECT_NE(std::string(DecodeImageHeader(bad_version).status().message()).find("format version"),
            std::string::npos);
  HeaderBytes reserved = bytes;
  reserved[80] = 1;
  EXPECT_NE(std::string(DecodeImageHeader(reserved).status().message()).find("reserved"),
            std::string::npos);
  HeaderBytes empty = bytes;
  std::memset(&empty[24], 0, 4);
  EXPECT_NE(std::string(DecodeImageHeader(empty).status().message()).find("payload size"),
            std::string::npos);
}

TEST(FirmwareVersionTest, ParsesAndFormatsSemver) {
  auto v = ParseVersion("12.0.345", 8);
  ASSERT_TRUE(v.ok());
  EXPECT_EQ(v->major, 12);
  EXPECT_EQ(v->minor, 0);
  EXPECT_EQ(v->patch, 345);
  char out[18];
  auto n = FormatVersion(*v, out);
  ASSERT_TRUE(n.ok());
  EXPECT_EQ(std::string(out, *n), "12.0.345");
  for (const char* bad : {"", "1", "1.2", "1.2.", ".1.2", "1..2", "1.2.3.4", "01.2.3", "1.2.3-rc1",
                          "1.2.65536", "a.b.c"}) {
    EXPECT_FALSE(ParseVersion(bad, std::strlen(bad)).ok()) << bad;
  }
  EXPECT_LT(CompareVersions({1, 9, 9}, {2, 0, 0}), 0);
  EXPECT_GT(CompareVersions({1, 10, 0}, {1, 9, 9}), 0);
}

}  // namespace
}  // namespace uwb::ota
