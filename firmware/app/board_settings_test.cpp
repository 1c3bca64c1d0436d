// board_settings.h: the verdicts, the ack, the stored record, and the wire sizes docs/protocol.md
// states ("Board settings").
#include "firmware/app/board_settings.h"

#include <gtest/gtest.h>

#include <array>
#include <cstring>
#include <string>

#include <pb_encode.h>

namespace uwb {
namespace {

TEST(BoardSettingsWire, TheLargestMessagesAreTheDocumentedSizes) {
  uwb_v1_BoardSettings m{0xFFFFFFFFu, 0xFFFFFFFFu};
  size_t n = 0;
  ASSERT_TRUE(pb_get_encoded_size(&n, uwb_v1_BoardSettings_fields, &m));
  EXPECT_EQ(n, 12u);
  uwb_v1_Downlink d = uwb_v1_Downlink_init_zero;
  d.items_count = 1;
  d.items[0].which_item = uwb_v1_DownlinkMessage_board_settings_tag;
  d.items[0].item.board_settings = m;
  ASSERT_TRUE(pb_get_encoded_size(&n, uwb_v1_Downlink_fields, &d));
  EXPECT_EQ(n, 16u);
  uwb_v1_BoardSettingsAck a = BoardSettingsAckOf(0xFFFFFFFFu, Status(StatusCode::kInvalidArgument, std::string(200, 'x').c_str()));
  EXPECT_EQ(std::strlen(a.error_detail), sizeof(a.error_detail) - 1) << "cut to fit";
  ASSERT_TRUE(pb_get_encoded_size(&n, uwb_v1_BoardSettingsAck_fields, &a));
  EXPECT_EQ(n, 73u);
}

TEST(BoardSettingsRecord, RoundTripsAndRefusesOtherRecords) {
  std::array<uint8_t, kBoardSettingsRecordBytes> rec{};
  const BoardSettingsState s{4000000001u, 16421};
  ASSERT_EQ(EncodeBoardSettings(s, rec).value(), kBoardSettingsRecordBytes);
  BoardSettingsState back;
  ASSERT_TRUE(DecodeBoardSettings(rec, &back).ok());
  EXPECT_EQ(back.sequence, s.sequence);
  EXPECT_EQ(back.antenna_delay_ticks, s.antenna_delay_ticks);
  std::array<uint8_t, kBoardSettingsRecordBytes> bad = rec;
  bad[0] = 2;  // another version
  EXPECT_EQ(DecodeBoardSettings(bad, &back).code(), StatusCode::kDataLoss);
  EXPECT_EQ(DecodeBoardSettings(std::span<const uint8_t>(rec.data(), 7), &back).code(), StatusCode::kDataLoss);
  EXPECT_EQ(EncodeBoardSettings(s, std::span<uint8_t>(rec.data(), 4)).status().code(), StatusCode::kOutOfRange);
}

}  // namespace
}  // namespace uwb
