#include "firmware/app/record_store.h"

#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "firmware/app/fake_platform_testutil.h"

namespace uwb {
namespace {

using testing::TearingStorage;

std::vector<uint8_t> Payload(char fill, size_t n) { return std::vector<uint8_t>(n, uint8_t(fill)); }

std::vector<uint8_t> LoadAll(const RecordStore& rs) {
  std::vector<uint8_t> buf(rs.max_payload());
  const Result<size_t> n = rs.Load(buf);
  if (!n.ok()) return {};
  buf.resize(n.value());
  return buf;
}

TEST(Crc32, MatchesTheStandardCheckValue) {
  const std::string s = "123456789";
  EXPECT_EQ(Crc32(std::span<const uint8_t>(reinterpret_cast<const uint8_t*>(s.data()), s.size())),
            0xCBF43926u);
}

TEST(RecordStore, FactoryNewHasNoRecordThenNewestWins) {
  TearingStorage st;
  RecordStore rs(&st, 256, 300);
  std::vector<uint8_t> buf(300);
  EXPECT_EQ(rs.Load(buf).status().code(), StatusCode::kNotFound);
  for (int i = 0; i < 5; ++i) {
    ASSERT_TRUE(rs.Save(Payload(char('a' + i), 100 + i)).ok());
    EXPECT_EQ(LoadAll(rs), Payload(char('a' + i), 100 + i));
    EXPECT_EQ(rs.sequence(), uint32_t(i + 1));
  }
  EXPECT_EQ(rs.Save(Payload('x', 300)).code(), StatusCode::kInvalidArgument);
  std::vector<uint8_t> small(10);
  EXPECT_EQ(rs.Load(small).status().code(), StatusCode::kResourceExhausted);
}

TEST(RecordStore, PowerLossAtEveryByteKeepsTheLastGoodRecord) {
  const auto old_rec = Payload('o', 200), new_rec = Payload('n', 180);
  // Bytes one Save() writes: header + payload.
  const size_t total = kRecordHeaderBytes + new_rec.size();
  for (int history = 1; history <= 2; ++history) {  // target slot empty, or holding an older copy
    for (size_t tear = 0; tear <= total; ++tear) {
      TearingStorage st;
      RecordStore rs(&st, 64, 256);
      if (history == 2) {
        ASSERT_TRUE(rs.Save(Payload('z', 150)).ok());
      }
      ASSERT_TRUE(rs.Save(old_rec).ok());
      st.tear_after_bytes = tear;
      const Status s = rs.Save(new_rec);
      st.Repower();
      const auto got = LoadAll(rs);
      if (tear < total) {
        EXPECT_EQ(s.code(), StatusCode::kUnavailable) << tear;
        EXPECT_EQ(got, old_rec) << "torn after " << tear << " bytes";
      } else {
        EXPECT_TRUE(s.ok());
        EXPECT_EQ(got, new_rec);
      }
      // And the store still works afterwards.
      ASSERT_TRUE(rs.Save(Payload('q', 10)).ok());
      EXPECT_EQ(LoadAll(rs), Payload('q', 10));
    }
  }
}

TEST(RecordStore, CorruptionOfTheNewestFallsBackToTheOther) {
  TearingStorage st;
  RecordStore rs(&st, 0, 128);
  ASSERT_TRUE(rs.Save(Payload('a', 50)).ok());  // slot 0
  ASSERT_TRUE(rs.Save(Payload('b', 50)).ok());  // slot 1
  st.bytes[128 + kRecordHeaderBytes + 7] ^= 0x10;  // bit flip in slot 1's payload
  EXPECT_EQ(LoadAll(rs), Payload('a', 50));
}

}  // namespace
}  // namespace uwb
