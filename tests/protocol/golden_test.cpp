// Golden vectors: the protoc C++ classes (gateway) and the nanopb structs (firmware) produce and read
// exactly the committed bytes of tests/protocol/golden/, and the committed sealed datagrams open.
#include <gtest/gtest.h>

#include <google/protobuf/util/message_differencer.h>
#include <pb_decode.h>
#include <pb_encode.h>

#include <map>
#include <memory>
#include <string>
#include <vector>

#include "core/protocol/frame_codec.h"
#include "core/protocol/handshake.h"
#include "core/protocol/protocol_init.h"
#include "tests/protocol/golden_io.h"
#include "tests/protocol/golden_messages.h"
#include "tests/protocol/golden_sealed.h"
#include "tests/protocol/nanopb_walk.h"

namespace uwb::golden {
namespace {

const std::string kDir = UWB_GOLDEN_DIR;

std::vector<uint8_t> Committed(const std::string& name) {
  std::vector<uint8_t> bytes;
  EXPECT_TRUE(ReadHexFile(kDir + "/" + name + ".hex", &bytes)) << name;
  return bytes;
}

template <typename T>
std::vector<uint8_t> NanoEncode(const pb_msgdesc_t* desc, const T& msg) {
  std::vector<uint8_t> buf(8192);
  pb_ostream_t os = pb_ostream_from_buffer(buf.data(), buf.size());
  EXPECT_TRUE(pb_encode(&os, desc, &msg)) << PB_GET_ERROR(&os);
  buf.resize(os.bytes_written);
  return buf;
}

template <typename T>
std::unique_ptr<T> NanoDecode(const pb_msgdesc_t* desc, const std::vector<uint8_t>& bytes) {
  auto msg = std::make_unique<T>();
  pb_istream_t is = pb_istream_from_buffer(bytes.data(), bytes.size());
  if (!pb_decode(&is, desc, msg.get())) {
    ADD_FAILURE() << "nanopb decode: " << PB_GET_ERROR(&is);
    return nullptr;
  }
  return msg;
}

std::vector<uint8_t> CppEncode(const google::protobuf::Message& m) {
  std::string s;
  EXPECT_TRUE(m.SerializeToString(&s));
  return std::vector<uint8_t>(s.begin(), s.end());
}

template <typename CppMsg>
void ExpectCppEquals(const CppMsg& expected, const std::vector<uint8_t>& bytes,
                     const std::string& what) {
  CppMsg parsed;
  ASSERT_TRUE(parsed.ParseFromArray(bytes.data(), static_cast<int>(bytes.size()))) << what;
  google::protobuf::util::MessageDifferencer diff;
  std::string report;
  diff.ReportDifferencesToString(&report);
  EXPECT_TRUE(diff.Compare(expected, parsed)) << what << ":\n" << report;
}

// The four checks of one golden message.
template <typename Case, typename Nano>
void CheckCase(const Case& c, const pb_msgdesc_t* desc) {
  SCOPED_TRACE(c.name);
  const std::vector<uint8_t> golden = Committed(c.name);
  ASSERT_FALSE(golden.empty());
  // 1. protoc C++ still writes the committed bytes.
  EXPECT_EQ(ToHex(CppEncode(c.cpp)), ToHex(golden)) << "C++ encoding changed";
  // 2. nanopb writes the same bytes from its independently built struct.
  const std::vector<uint8_t> nano_bytes = NanoEncode(desc, c.nano);
  EXPECT_EQ(ToHex(nano_bytes), ToHex(golden)) << "nanopb encoding differs";
  // 3. nanopb reads the C++-made bytes back into its struct, field for field.
  std::unique_ptr<Nano> decoded = NanoDecode<Nano>(desc, golden);
  ASSERT_NE(decoded, nullptr);
  EXPECT_EQ(CompareNanopb(desc, &c.nano, decoded.get()), "") << "nanopb decode differs at that field";
  // 4. protoc C++ reads the nanopb-made bytes, field for field.
  ExpectCppEquals(c.cpp, nano_bytes, "C++ decode of nanopb bytes");
}

TEST(ProtocolGolden, UplinkMessagesBothWays) {
  const auto cases = UplinkCases();
  EXPECT_EQ(cases.size(), 12u);
  for (const UplinkCase& c : cases) CheckCase<UplinkCase, uwb_v1_Uplink>(c, uwb_v1_Uplink_fields);
}

TEST(ProtocolGolden, DownlinkMessagesBothWays) {
  const auto cases = DownlinkCases();
  EXPECT_EQ(cases.size(), 12u);
  for (const DownlinkCase& c : cases) {
    CheckCase<DownlinkCase, uwb_v1_Downlink>(c, uwb_v1_Downlink_fields);
  }
}

TEST(ProtocolGolden, EveryMessageTypeHasAVector) {
  // Each oneof member of UplinkMessage / DownlinkMessage appears in at least one golden case.
  std::map<int, int> up, down;
  for (const UplinkCase& c : UplinkCases()) {
    for (const auto& item : c.cpp.items()) ++up[item.item_case()];
  }
  for (const DownlinkCase& c : DownlinkCases()) {
    for (const auto& item : c.cpp.items()) ++down[item.item_case()];
  }
  const auto* up_desc = uwb::v1::UplinkMessage::descriptor()->oneof_decl(0);
  for (int i = 0; i < up_desc->field_count(); ++i) {
    EXPECT_GT(up[up_desc->field(i)->number()], 0) << up_desc->field(i)->name();
  }
  const auto* down_desc = uwb::v1::DownlinkMessage::descriptor()->oneof_decl(0);
  for (int i = 0; i < down_desc->field_count(); ++i) {
    EXPECT_GT(down[down_desc->field(i)->number()], 0) << down_desc->field(i)->name();
  }
}

TEST(ProtocolGolden, ComparerSeesADifference) {
  // The field-for-field comparison is not vacuous: a one-field change is reported with its path.
  DownlinkCase c = DownlinkCases()[1];  // config push
  auto changed = std::make_unique<uwb_v1_Downlink>(c.nano);
  changed->items[0].item.config_push.anchors[2].range_bias_m = 0.5f;
  EXPECT_EQ(CompareNanopb(uwb_v1_Downlink_fields, &c.nano, changed.get()), "1[0].2.2[2].6 (value)");
  changed = std::make_unique<uwb_v1_Downlink>(c.nano);
  changed->items[0].item.config_push.filter.has_gate_sigma = false;
  EXPECT_EQ(CompareNanopb(uwb_v1_Downlink_fields, &c.nano, changed.get()), "1[0].2.5.5 (presence)");
}

TEST(ProtocolGolden, NanopbStructsAreFixedSize) {
  EXPECT_EQ(FindCallbackField(uwb_v1_Uplink_fields), "");
  EXPECT_EQ(FindCallbackField(uwb_v1_Downlink_fields), "");
}

TEST(ProtocolGolden, EveryItemFitsInOneSealedDatagram) {
  // Largest encoding of one item inside an Uplink/Downlink (tag + length prefix + message).
  static_assert(uwb_v1_UplinkMessage_size + 3 <= kMaxSealedPayloadBytes);
  // Except a ConfigPush at nanopb's bound (every varint counted at 5 bytes; docs/protocol.md
  // "Multi-part ConfigPush"): what is really sent, the largest part of a 64-anchor table with 16
  // bounds vertices and a plan, fits, measured (board_config_test
  // TheLargestConfigPushPartFitsOneDatagram, config_parts_test).
  static_assert(uwb_v1_DownlinkMessage_size == uwb_v1_ConfigPush_size + 3);
  static_assert(uwb_v1_DownlinkMessage_size + 3 > kMaxSealedPayloadBytes);
  static_assert(uwb_v1_Hello_size + 3 <= kMaxDatagramBytes - kFrameHeaderBytes);
  RecordProperty("uplink_message_max_bytes", uwb_v1_UplinkMessage_size);
  RecordProperty("downlink_message_max_bytes", uwb_v1_DownlinkMessage_size);
  SUCCEED();
}

TEST(ProtocolGolden, NanopbRejectsWrongKeyLength) {
  // A Hello whose public key is not 32 bytes does not decode on the nanopb side.
  uwb::v1::Uplink m = UplinkCases()[0].cpp;
  m.mutable_items(0)->mutable_hello()->set_public_key(std::string(31, 'k'));
  const auto bytes = CppEncode(m);
  auto msg = std::make_unique<uwb_v1_Uplink>();
  pb_istream_t is = pb_istream_from_buffer(bytes.data(), bytes.size());
  EXPECT_FALSE(pb_decode(&is, uwb_v1_Uplink_fields, msg.get()));
}

void CheckSealed(Direction direction, const char* case_name) {
  SCOPED_TRACE(SealedVectorFile(direction));
  ASSERT_TRUE(ProtocolInit().ok());
  std::map<std::string, std::string> file;
  ASSERT_TRUE(ReadKeyValueFile(kDir + "/" + SealedVectorFile(direction), &file));
  // Every committed value is what the code computes today.
  const Entries now = MakeSealedVector(direction, Committed(case_name));
  ASSERT_FALSE(now.empty());
  EXPECT_EQ(file.size(), now.size());
  for (const auto& [key, value] : now) EXPECT_EQ(file[key], value) << key;

  // And the committed datagram opens with keys derived from the committed seeds alone.
  std::vector<uint8_t> board_seed, gateway_seed, datagram, payload;
  ASSERT_TRUE(FromHex(file["board_seed"], &board_seed));
  ASSERT_TRUE(FromHex(file["gateway_seed"], &gateway_seed));
  ASSERT_TRUE(FromHex(file["datagram"], &datagram));
  ASSERT_TRUE(FromHex(file["payload"], &payload));
  KeySeed bs, gs;
  ASSERT_EQ(board_seed.size(), bs.size());
  ASSERT_EQ(gateway_seed.size(), gs.size());
  std::copy(board_seed.begin(), board_seed.end(), bs.begin());
  std::copy(gateway_seed.begin(), gateway_seed.end(), gs.begin());
  KeyPair board, gateway;
  SessionKeys bk, gk;
  ASSERT_TRUE(KeyPairFromSeed(bs, &board).ok());
  ASSERT_TRUE(KeyPairFromSeed(gs, &gateway).ok());
  std::vector<uint8_t> board_nonce, gateway_nonce;
  ASSERT_TRUE(FromHex(file["board_nonce"], &board_nonce));
  ASSERT_TRUE(FromHex(file["gateway_nonce"], &gateway_nonce));
  HandshakeNonces nonces;
  ASSERT_EQ(board_nonce.size(), nonces.board.size());
  ASSERT_EQ(gateway_nonce.size(), nonces.gateway.size());
  std::copy(board_nonce.begin(), board_nonce.end(), nonces.board.begin());
  std::copy(gateway_nonce.begin(), gateway_nonce.end(), nonces.gateway.begin());
  ASSERT_TRUE(BoardHandshakeKeys(board, gateway.public_key, nonces, &bk).ok());
  ASSERT_TRUE(GatewayHandshakeKeys(gateway, board.public_key, nonces, &gk).ok());
  const bool up = direction == Direction::kUplink;
  FrameOpener opener(direction);
  opener.SetSession(kGoldenDeviceId, up ? gk.rx : bk.rx);
  std::vector<uint8_t> plain(kMaxDatagramBytes);
  OpenedFrame f = opener.Open(datagram, plain);
  ASSERT_EQ(f.kind, OpenedFrame::Kind::kSealed) << RejectReasonName(f.reason);
  EXPECT_EQ(f.header.counter, up ? kGoldenUplinkCounter : kGoldenDownlinkCounter);
  plain.resize(f.payload_size);
  EXPECT_EQ(ToHex(plain), ToHex(payload));
  EXPECT_EQ(ToHex(plain), ToHex(Committed(case_name)));
  if (up) {
    ExpectCppEquals(UplinkCases()[5].cpp, plain, "sealed uplink payload");
  } else {
    ExpectCppEquals(DownlinkCases()[3].cpp, plain, "sealed downlink payload");
  }
}

TEST(ProtocolGolden, SealedUplinkDatagram) { CheckSealed(Direction::kUplink, kSealedUplinkCase); }
TEST(ProtocolGolden, SealedDownlinkDatagram) {
  CheckSealed(Direction::kDownlink, kSealedDownlinkCase);
}

}  // namespace
}  // namespace uwb::golden
