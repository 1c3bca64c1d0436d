// The whole board (Board + GatewaySession + TagApp) against fake hal objects and a scripted
// gateway that speaks the real protocol (core/protocol framing, nanopb payloads).
#include "firmware/app/board.h"

#include <gtest/gtest.h>

#include <cstring>
#include <string>
#include <type_traits>
#include <vector>

#include <pb_decode.h>
#include <pb_encode.h>

#include "core/protocol/frame_codec.h"
#include "core/protocol/handshake.h"
#include "core/protocol/protocol_init.h"
#include "firmware/app/fake_platform_testutil.h"
#include "firmware/app/fake_radio_testutil.h"
#include "firmware/app/tdma.h"

namespace uwb {
namespace {

constexpr uint64_t kDevice = 0xDECA000000000101ull;
constexpr int64_t kMs = 1'000'000;

class BoardTest : public ::testing::Test {
 protected:
  void SetUp() override {
    ASSERT_TRUE(ProtocolInit().ok());
    ASSERT_TRUE(GenerateKeyPair(&gateway_).ok());
    prov_.device_id = kDevice;
    prov_.has_gateway = true;
    prov_.gateway_public_key = gateway_.public_key;
    prov_.gateway.port = 7710;
    board_ = std::make_unique<Board>(BoardPlatform{&radio_, &clock_, &storage_, &udp_, nullptr}, prov_);
    ASSERT_TRUE(board_->Boot().ok());
  }
  void TearDown() override { EXPECT_EQ(unopened_, expected_unopened_) << "uplinks the gateway could not open"; }

  // Opens every datagram the board sent since the last call. An unsealed Hello is remembered (its
  // nonce, for Challenge()); a sealed frame that opens under a Challenge's keys (the proof) makes
  // them the session, as uwbd does.
  std::vector<uwb_v1_UplinkMessage> Uplinks(int* hellos = nullptr) {
    std::vector<uwb_v1_UplinkMessage> out;
    for (; seen_ < udp_.sent.size(); ++seen_) {
      const std::vector<uint8_t> d = udp_.sent[seen_];
      std::vector<uint8_t> payload(d.size());
      OpenedFrame f = opener_.Open(d, payload);
      if (!f.ok() && !pending_.empty()) {
        for (const SessionKeys& k : pending_) {
          FrameOpener candidate(Direction::kUplink);
          candidate.SetSession(kDevice, k.rx);
          f = candidate.Open(d, payload);
          if (!f.ok()) continue;
          opener_ = candidate;
          tx_key_ = k.tx;
          downlink_counter_ = 0;
          need_handshake_ = false;
          ++proofs_;
          pending_.clear();
          break;
        }
      }
      if (!f.ok()) {
        ++unopened_;  // checked in TearDown
        continue;
      }
      uwb_v1_Uplink up = uwb_v1_Uplink_init_zero;
      pb_istream_t is = pb_istream_from_buffer(payload.data(), f.payload_size);
      EXPECT_TRUE(pb_decode(&is, uwb_v1_Uplink_fields, &up));
      for (size_t i = 0; i < up.items_count; ++i) {
        const uwb_v1_UplinkMessage& m = up.items[i];
        if (m.which_item == uwb_v1_UplinkMessage_hello_tag && f.kind == OpenedFrame::Kind::kHello) {
          EXPECT_EQ(m.item.hello.device_id, kDevice);
          if (hellos) ++*hellos;
          std::memcpy(board_public_.data(), m.item.hello.public_key, 32);
          std::memcpy(board_nonce_.data(), m.item.hello.board_nonce, kHandshakeNonceBytes);
          need_handshake_ = true;
        }
        out.push_back(m);
      }
    }
    return out;
  }

  static std::vector<uint8_t> ChallengeFrame(const HandshakeNonce* board, const HandshakeNonce* gateway) {
    uwb_v1_Downlink d = uwb_v1_Downlink_init_zero;
    d.items_count = 1;
    d.items[0].which_item = uwb_v1_DownlinkMessage_challenge_tag;
    uwb_v1_Challenge& c = d.items[0].item.challenge;
    if (board != nullptr) {
      c.board_nonce.size = kHandshakeNonceBytes;
      std::memcpy(c.board_nonce.bytes, board->data(), kHandshakeNonceBytes);
      c.gateway_nonce.size = kHandshakeNonceBytes;
      std::memcpy(c.gateway_nonce.bytes, gateway->data(), kHandshakeNonceBytes);
    }
    std::vector<uint8_t> payload(kMaxDatagramBytes), frame(kMaxDatagramBytes);
    pb_ostream_t os = pb_ostream_from_buffer(payload.data(), payload.size());
    EXPECT_TRUE(pb_encode(&os, uwb_v1_Downlink_fields, &d));
    const Result<size_t> n =
        EncodeChallengeFrame(kDevice, std::span<const uint8_t>(payload.data(), os.bytes_written), frame);
    EXPECT_TRUE(n.ok());
    frame.resize(n.ok() ? n.value() : 0);
    return frame;
  }

  // The gateway answers the board's last unsealed Hello with a Challenge (fresh gateway nonce) and
  // reads the proof.
  void Challenge() {
    HandshakeNonces n;
    n.board = board_nonce_;
    ASSERT_TRUE(RandomNonce(&n.gateway).ok());
    SessionKeys k;
    ASSERT_TRUE(GatewayHandshakeKeys(gateway_, board_public_, n, &k).ok());
    pending_.push_back(k);
    last_challenge_ = ChallengeFrame(&n.board, &n.gateway);
    udp_.inbound.push_back(last_challenge_);
    Advance(20 * kMs);
    Uplinks();
  }

  void SendDownlink(const uwb_v1_DownlinkMessage& m) {
    uwb_v1_Downlink d = uwb_v1_Downlink_init_zero;
    d.items_count = 1;
    d.items[0] = m;
    std::vector<uint8_t> payload(kMaxDatagramBytes), frame(kMaxDatagramBytes);
    pb_ostream_t os = pb_ostream_from_buffer(payload.data(), payload.size());
    ASSERT_TRUE(pb_encode(&os, uwb_v1_Downlink_fields, &d));
    FrameSealer sealer(Direction::kDownlink, kDevice, tx_key_, ++downlink_counter_);
    const Result<size_t> n = sealer.Seal(std::span<const uint8_t>(payload.data(), os.bytes_written), frame);
    ASSERT_TRUE(n.ok());
    frame.resize(n.value());
    last_downlink_ = frame;
    udp_.inbound.push_back(frame);
  }

  // Completes a handshake if the board said Hello since the last one, then welcomes it.
  void Welcome(uint32_t address) {
    Uplinks();
    if (need_handshake_) Challenge();
    ASSERT_FALSE(need_handshake_) << "the board sent no proof";
    uwb_v1_DownlinkMessage m = uwb_v1_DownlinkMessage_init_zero;
    m.which_item = uwb_v1_DownlinkMessage_welcome_tag;
    m.item.welcome.result = uwb_v1_EnrollmentResult_ENROLLMENT_RESULT_ACCEPTED;
    m.item.welcome.short_address = address;
    SendDownlink(m);
    Advance(20 * kMs);
  }

  static uwb_v1_ConfigPush GoodPush(uint32_t revision) {
    uwb_v1_ConfigPush p = uwb_v1_ConfigPush_init_zero;
    p.revision = revision;
    p.anchors_count = 3;
    for (uint32_t i = 0; i < 3; ++i) {
      p.anchors[i] = uwb_v1_AnchorConfig{2 + i, float(i), float(2 * i), 2.5f, 16390, 0};
    }
    p.has_schedule = true;
    p.schedule = uwb_v1_RangingSchedule{uwb_v1_RangingMethod_RANGING_METHOD_ONE_TO_MANY_DS_TWR,
                                        100000, 2, 4, 5000, 0, 0, 0};
    p.has_filter = true;
    p.filter.has_range_sigma_m = true;
    p.filter.range_sigma_m = 0.2f;
    return p;
  }

  uwb_v1_ConfigAck PushConfig(const uwb_v1_ConfigPush& p) {
    uwb_v1_DownlinkMessage m = uwb_v1_DownlinkMessage_init_zero;
    m.which_item = uwb_v1_DownlinkMessage_config_push_tag;
    m.item.config_push = p;
    SendDownlink(m);
    Advance(20 * kMs);
    for (const auto& u : Uplinks()) {
      if (u.which_item == uwb_v1_UplinkMessage_config_ack_tag) return u.item.config_ack;
    }
    ADD_FAILURE() << "no ConfigAck";
    return {};
  }

  uwb_v1_CommandAck SendCommand(uwb_v1_CommandType type, uint32_t duration_ms = 0) {
    uwb_v1_DownlinkMessage m = uwb_v1_DownlinkMessage_init_zero;
    m.which_item = uwb_v1_DownlinkMessage_command_tag;
    m.item.command = uwb_v1_Command{++command_id_, type, duration_ms};
    SendDownlink(m);
    Advance(15 * kMs);
    for (const auto& u : Uplinks()) {
      if (u.which_item == uwb_v1_UplinkMessage_command_ack_tag) return u.item.command_ack;
    }
    ADD_FAILURE() << "no CommandAck";
    return {};
  }

  void Advance(int64_t dt_ns) { clock_.AdvanceTo(clock_.now_ns + dt_ns); }

  // TagSchedule for `revision`: slot `slot` of 4 (5 ms) of the 100 ms superframe, divider/offset,
  // the anchors by id (positions are not needed: the tag takes its table's).
  static uwb_v1_TagSchedule Schedule(uint32_t revision, uint32_t sequence, uint32_t slot, uint32_t divider,
                                     uint32_t offset, std::vector<uint32_t> anchors) {
    uwb_v1_TagSchedule t = uwb_v1_TagSchedule_init_zero;
    t.config_revision = revision;
    t.sequence = sequence;
    t.has_schedule = true;
    t.schedule = uwb_v1_RangingSchedule{uwb_v1_RangingMethod_RANGING_METHOD_UNSPECIFIED, 100000, slot, 4,
                                        5000, 0, divider, offset};
    for (uint32_t id : anchors) t.anchors[t.anchors_count++] = uwb_v1_AnchorConfig{id, 0, 0, 0, 0, 0};
    return t;
  }

  uwb_v1_TagScheduleAck SendTagSchedule(const uwb_v1_TagSchedule& t) {
    uwb_v1_DownlinkMessage m = uwb_v1_DownlinkMessage_init_zero;
    m.which_item = uwb_v1_DownlinkMessage_tag_schedule_tag;
    m.item.tag_schedule = t;
    SendDownlink(m);
    Advance(20 * kMs);
    uwb_v1_TagScheduleAck ack{};
    int acks = 0;
    for (const auto& u : Uplinks()) {
      if (u.which_item == uwb_v1_UplinkMessage_tag_schedule_ack_tag) {
        ack = u.item.tag_schedule_ack;
        ++acks;
      }
    }
    EXPECT_EQ(acks, 1) << "one TagScheduleAck per TagSchedule";
    return ack;
  }

  uwb_v1_BoardSettingsAck SendBoardSettings(uint32_t sequence, uint32_t delay) {
    uwb_v1_DownlinkMessage m = uwb_v1_DownlinkMessage_init_zero;
    m.which_item = uwb_v1_DownlinkMessage_board_settings_tag;
    m.item.board_settings = uwb_v1_BoardSettings{sequence, delay};
    SendDownlink(m);
    Advance(20 * kMs);
    uwb_v1_BoardSettingsAck ack{};
    int acks = 0;
    for (const auto& u : Uplinks()) {
      if (u.which_item == uwb_v1_UplinkMessage_board_settings_ack_tag) {
        ack = u.item.board_settings_ack;
        ++acks;
      }
    }
    EXPECT_EQ(acks, 1) << "one BoardSettingsAck per BoardSettings";
    return ack;
  }

  struct Poll {
    int64_t t_ns;  // when it went out (the clock steps 1 ms; slots start on whole ms)
    std::vector<uint16_t> anchors;
  };
  // Runs the board for dt_ns in 1 ms steps and returns the polls it sent.
  std::vector<Poll> PollsFor(int64_t dt_ns) {
    std::vector<Poll> polls;
    const int64_t end = clock_.now_ns + dt_ns;
    size_t seen = radio_.sent.size();
    while (clock_.now_ns < end) {
      Advance(kMs);
      for (; seen < radio_.sent.size(); ++seen) {
        TwrFrame f;
        if (!DecodeTwrFrame(radio_.sent[seen].bytes, &f).ok() || f.function != TwrFunction::kPoll) continue;
        polls.push_back(Poll{clock_.now_ns, std::vector<uint16_t>(f.poll.anchors.begin(), f.poll.anchors.begin() + f.poll.count)});
      }
    }
    Uplinks();  // the reports of those rounds
    return polls;
  }

  // Enrolled, running GoodPush(5): anchors 2, 3, 4; slot 2 of 4 (5 ms) every 100 ms.
  void EnrollAndConfigure() {
    Advance(10 * kMs);
    Uplinks();
    Welcome(0x0101);
    ASSERT_EQ(PushConfig(GoodPush(5)).result, uwb_v1_ConfigResult_CONFIG_RESULT_APPLIED);
  }

  testing::FakeRadio radio_;
  testing::FakeClock clock_;
  testing::TearingStorage storage_;
  testing::FakeUdp udp_;
  BoardProvisioning prov_;
  std::unique_ptr<Board> board_;
  KeyPair gateway_;
  PublicKey board_public_{};
  HandshakeNonce board_nonce_{};
  bool need_handshake_ = false;
  std::vector<SessionKeys> pending_;  // keys of Challenges whose proof has not arrived
  std::vector<uint8_t> last_challenge_;
  int proofs_ = 0;
  int unopened_ = 0;           // datagrams of the board the gateway could not open
  int expected_unopened_ = 0;
  SessionKey tx_key_{};
  FrameOpener opener_{Direction::kUplink};
  uint64_t downlink_counter_ = 0;
  uint32_t command_id_ = 0;
  size_t seen_ = 0;
  std::vector<uint8_t> last_downlink_;
};

TEST_F(BoardTest, FactoryNewSendsHelloEverySecondUntilWelcomeThenHeartbeats) {
  Advance(3500 * kMs);
  int hellos = 0;
  auto up = Uplinks(&hellos);
  EXPECT_EQ(hellos, 4);  // t = 0, 1, 2, 3 s
  EXPECT_TRUE(radio_.sent.empty());  // no address, no config: no ranging
  EXPECT_FALSE(board_->session().welcomed());
  Welcome(0x0101);
  EXPECT_TRUE(board_->session().welcomed());
  EXPECT_EQ(board_->short_address(), 0x0101);
  Advance(3000 * kMs);
  hellos = 0;
  int heartbeats = 0;
  for (const auto& u : Uplinks(&hellos)) heartbeats += u.which_item == uwb_v1_UplinkMessage_heartbeat_tag;
  EXPECT_EQ(hellos, 0);
  EXPECT_GE(heartbeats, 3);
  EXPECT_LE(heartbeats, 4);
  EXPECT_TRUE(radio_.sent.empty());  // still no config
}

TEST_F(BoardTest, ConfigPushIsValidatedAppliedPersistedAndSurvivesReboot) {
  Advance(10 * kMs);  // the first Hello goes out
  Uplinks();
  Welcome(0x0101);
  const PublicKey key = board_public_;
  const uwb_v1_ConfigAck ack = PushConfig(GoodPush(5));
  EXPECT_EQ(ack.revision, 5u);
  EXPECT_EQ(ack.result, uwb_v1_ConfigResult_CONFIG_RESULT_APPLIED);
  EXPECT_STREQ(ack.error_detail, "");
  EXPECT_EQ(board_->config().revision, 5u);
  EXPECT_FLOAT_EQ(float(board_->config().filter.range_sigma_m), 0.2f);
  // TDMA: the first poll goes out at the start of slot 2 (10 ms into each 100 ms superframe).
  const int64_t slot = NextSlotStartNs(board_->config().schedule, clock_.now_ns + 1);
  EXPECT_EQ(slot % (100 * kMs), 10 * kMs);
  const size_t before = radio_.sent.size();
  clock_.AdvanceTo(slot - 1000);
  EXPECT_EQ(radio_.sent.size(), before);
  clock_.AdvanceTo(slot);
  ASSERT_EQ(radio_.sent.size(), before + 1);
  TwrFrame f;
  ASSERT_TRUE(DecodeTwrFrame(radio_.sent.back().bytes, &f).ok());
  EXPECT_EQ(f.function, TwrFunction::kPoll);
  EXPECT_EQ(f.poll.count, 3);
  EXPECT_EQ(f.mac.src, 0x0101);

  EXPECT_EQ(SendCommand(uwb_v1_CommandType_COMMAND_TYPE_REBOOT, 100).result,
            uwb_v1_CommandResult_COMMAND_RESULT_DONE);
  Advance(200 * kMs);
  EXPECT_EQ(board_->counters().boots, 2u);
  EXPECT_EQ(board_->config().revision, 5u);  // booted from storage
  EXPECT_TRUE(board_->session().enrolled());
  EXPECT_EQ(board_->short_address(), 0x0101);  // known before the new session
  EXPECT_FALSE(board_->session().welcomed()) << "a reboot needs a new session";
  EXPECT_EQ(board_->session().public_key(), key);  // key pair generated once
  int hellos = 0;
  Uplinks(&hellos);
  EXPECT_GE(hellos, 1);
  Welcome(0x0101);
  EXPECT_TRUE(board_->session().welcomed());
  Advance(2000 * kMs);
  hellos = 0;
  Uplinks(&hellos);
  EXPECT_EQ(hellos, 0);
}

// Site bounds travel in the push and in the stored record: a 64-anchor table with every bounds
// vertex (the largest the gateway sends) travels in 3 parts; with part 1 lost the board holds the
// others and acks nothing; the gateway's resend of every part completes it: applied, acked once
// per part resent after that, stored (all 64) and read back after a reboot.
TEST_F(BoardTest, LargestMultiPartConfigPushWithSiteBoundsIsAppliedAndSurvivesReboot) {
  Advance(10 * kMs);
  Uplinks();
  Welcome(0x0101);
  BoardConfig big;
  uwb_v1_ConfigPush head = GoodPush(5);
  head.anchors_count = 0;
  head.has_bounds = true;
  head.bounds.floor_count = 16;
  for (int i = 0; i < 16; ++i) {
    const double a = 2 * 3.14159265358979 * i / 16;
    head.bounds.floor[i] = uwb_v1_FloorVertex{float(-9000 + 500 * std::cos(a)), float(9000 + 500 * std::sin(a))};
  }
  head.bounds.has_z_min_m = head.bounds.has_z_max_m = true;
  head.bounds.z_min_m = -9999.5f;
  head.bounds.z_max_m = 9999.5f;
  ASSERT_TRUE(ConfigFromPush(head, BoardConfig{}, &big).ok());
  big.anchor_count = kMaxSiteAnchors;
  for (uint32_t i = 0; i < kMaxSiteAnchors; ++i) {
    big.anchors[i] = AnchorEntry{uint16_t(2 + i), -9999.5f + float(i), 9999.25f, -9999.125f, 65535, -9.5f};
  }
  ASSERT_EQ(ConfigPartCount(big), 3u);
  uwb_v1_ConfigPush parts[3];
  for (size_t i = 0; i < 3; ++i) ConfigToPart(big, i, &parts[i]);
  auto send = [&](const uwb_v1_ConfigPush& p) {
    uwb_v1_DownlinkMessage m = uwb_v1_DownlinkMessage_init_zero;
    m.which_item = uwb_v1_DownlinkMessage_config_push_tag;
    m.item.config_push = p;
    SendDownlink(m);
    Advance(20 * kMs);
    int acks = 0;
    for (const auto& u : Uplinks()) {
      if (u.which_item != uwb_v1_UplinkMessage_config_ack_tag) continue;
      EXPECT_EQ(u.item.config_ack.revision, 5u);
      EXPECT_EQ(u.item.config_ack.result, uwb_v1_ConfigResult_CONFIG_RESULT_APPLIED) << u.item.config_ack.error_detail;
      ++acks;
    }
    return acks;
  };
  EXPECT_EQ(send(parts[2]), 0);
  EXPECT_EQ(send(parts[0]), 0);  // part 1 lost
  EXPECT_EQ(board_->config().revision, 0u);
  EXPECT_EQ(send(parts[0]), 0) << "held already";
  EXPECT_EQ(send(parts[1]), 1) << "the last part completes the revision";
  EXPECT_EQ(send(parts[2]), 1) << "a part of the applied revision: acked again";
  EXPECT_EQ(board_->config().anchor_count, kMaxSiteAnchors);
  EXPECT_EQ(board_->config().bounds.vertex_count, 16u);
  EXPECT_EQ(board_->counters().config_store_errors, 0u);
  EXPECT_EQ(board_->counters().configs_applied, 1u);

  ASSERT_EQ(SendCommand(uwb_v1_CommandType_COMMAND_TYPE_REBOOT).result,
            uwb_v1_CommandResult_COMMAND_RESULT_DONE);
  Advance(50 * kMs);
  EXPECT_EQ(board_->counters().boots, 2u);
  EXPECT_EQ(board_->counters().config_store_errors, 0u);
  EXPECT_EQ(board_->config().revision, 5u);  // booted from storage, bounds included
  ASSERT_EQ(board_->config().bounds.vertex_count, 16u);
  EXPECT_EQ(board_->config().bounds.vertices[3].x(), Scalar(head.bounds.floor[3].x_m));
  EXPECT_TRUE(board_->config().bounds.has_height);
  ASSERT_EQ(board_->config().anchor_count, kMaxSiteAnchors);
  EXPECT_EQ(board_->config().anchors[63].id, 65u);
  EXPECT_EQ(board_->config().anchors[63].x_m, -9999.5f + 63);
}

// A board upgraded from single-part config records boots its old config from the legacy slots.
TEST_F(BoardTest, ALegacyConfigRecordIsReadWhenTheNewRecordsHoldNone) {
  Advance(10 * kMs);
  Uplinks();
  Welcome(0x0101);
  BoardConfig c;
  ASSERT_TRUE(ConfigFromPush(GoodPush(3), BoardConfig{}, &c).ok());
  uwb_v1_ConfigPush p;
  ConfigToPart(c, 0, &p);
  std::array<uint8_t, kConfigSlotBytes> buf{};
  const Result<size_t> n = EncodeConfigPush(p, buf);
  ASSERT_TRUE(n.ok());
  RecordStore legacy(&storage_, kConfigStorageOffset, kConfigSlotBytes);
  ASSERT_TRUE(legacy.Save(std::span<const uint8_t>(buf.data(), n.value())).ok());
  ASSERT_EQ(SendCommand(uwb_v1_CommandType_COMMAND_TYPE_REBOOT).result, uwb_v1_CommandResult_COMMAND_RESULT_DONE);
  Advance(50 * kMs);
  EXPECT_EQ(board_->counters().config_store_errors, 0u);
  EXPECT_EQ(board_->config().revision, 3u);
  EXPECT_EQ(board_->config().anchor_count, 3u);
}

TEST_F(BoardTest, BadOrStaleConfigPushIsRefusedAndTheOldConfigStays) {
  Advance(10 * kMs);  // the first Hello goes out
  Uplinks();
  Welcome(0x0101);
  ASSERT_EQ(PushConfig(GoodPush(5)).result, uwb_v1_ConfigResult_CONFIG_RESULT_APPLIED);

  uwb_v1_ConfigPush dup = GoodPush(6);
  dup.anchors[2].id = dup.anchors[0].id;
  uwb_v1_ConfigAck ack = PushConfig(dup);
  EXPECT_EQ(ack.revision, 6u);
  EXPECT_EQ(ack.result, uwb_v1_ConfigResult_CONFIG_RESULT_INVALID);
  EXPECT_NE(std::string(ack.error_detail).find("anchors.id"), std::string::npos) << ack.error_detail;

  uwb_v1_ConfigPush bad_slot = GoodPush(7);
  bad_slot.schedule.slot_index = 9;
  ack = PushConfig(bad_slot);
  EXPECT_EQ(ack.result, uwb_v1_ConfigResult_CONFIG_RESULT_INVALID);
  EXPECT_NE(std::string(ack.error_detail).find("slot_index"), std::string::npos);

  uwb_v1_ConfigPush bad_filter = GoodPush(8);
  bad_filter.filter.has_gate_sigma = true;
  bad_filter.filter.gate_sigma = -1;
  EXPECT_EQ(PushConfig(bad_filter).result, uwb_v1_ConfigResult_CONFIG_RESULT_INVALID);

  EXPECT_EQ(PushConfig(GoodPush(4)).result, uwb_v1_ConfigResult_CONFIG_RESULT_STALE);
  EXPECT_EQ(board_->config().revision, 5u);
  EXPECT_EQ(board_->counters().configs_refused, 4u);
  // Nothing refused reached storage either.
  ASSERT_EQ(SendCommand(uwb_v1_CommandType_COMMAND_TYPE_REBOOT).result,
            uwb_v1_CommandResult_COMMAND_RESULT_DONE);
  Advance(50 * kMs);
  EXPECT_EQ(board_->config().revision, 5u);
  EXPECT_EQ(board_->config().anchors[2].id, 4);
}

// Stores a number that names no enumerator into a nanopb enum field, as pb_decode does for such a
// value on the wire (proto3 enums are open). Byte copy: no enum-typed store.
template <typename E>
void SetRawEnum(E* field, int32_t value) {
  const std::underlying_type_t<E> v = static_cast<std::underlying_type_t<E>>(value);
  std::memcpy(field, &v, sizeof v);
}

// Found by fuzz/config_push_fuzz.cpp: the board switched on decoded enum fields directly, an
// undefined-behaviour load for values outside the enum (UBSan aborts the ASan build of this test
// without the fix). Such values are refused naming the field, or treated as unknown.
TEST_F(BoardTest, EnumValuesOutsideTheProtoAreRefusedNotTrusted) {
  Advance(10 * kMs);  // the first Hello goes out
  Uplinks();
  uwb_v1_DownlinkMessage welcome = uwb_v1_DownlinkMessage_init_zero;
  welcome.which_item = uwb_v1_DownlinkMessage_welcome_tag;
  SetRawEnum(&welcome.item.welcome.result, 77);
  welcome.item.welcome.short_address = 0x0101;
  SendDownlink(welcome);  // not ACCEPTED: the board keeps asking
  Advance(20 * kMs);
  Welcome(0x0101);
  ASSERT_EQ(PushConfig(GoodPush(5)).result, uwb_v1_ConfigResult_CONFIG_RESULT_APPLIED);

  auto with_phy = [](uint32_t revision) {
    uwb_v1_ConfigPush p = GoodPush(revision);
    p.has_phy = true;
    p.phy = uwb_v1_PhySettings{5, 128, uwb_v1_Prf_PRF_64M, uwb_v1_DataRate_DATA_RATE_6M8, 9,
                               uwb_v1_SfdType_SFD_TYPE_IEEE_4Z_8};
    return p;
  };
  ASSERT_EQ(PushConfig(with_phy(6)).result, uwb_v1_ConfigResult_CONFIG_RESULT_APPLIED);
  struct Case {
    uint32_t revision;
    const char* field;
  };
  for (const Case& c : {Case{7, "phy.prf"}, Case{8, "phy.data_rate"}, Case{9, "phy.sfd"}, Case{10, "schedule.method"}}) {
    uwb_v1_ConfigPush p = with_phy(c.revision);
    const std::string field = c.field;
    if (field == "phy.prf") SetRawEnum(&p.phy.prf, 49151);
    if (field == "phy.data_rate") SetRawEnum(&p.phy.data_rate, 49151);
    if (field == "phy.sfd") SetRawEnum(&p.phy.sfd, -3);
    if (field == "schedule.method") SetRawEnum(&p.schedule.method, 1000);
    const uwb_v1_ConfigAck ack = PushConfig(p);
    EXPECT_EQ(ack.result, uwb_v1_ConfigResult_CONFIG_RESULT_INVALID) << c.field;
    EXPECT_NE(std::string(ack.error_detail).find(c.field), std::string::npos) << ack.error_detail;
  }
  uwb_v1_ConfigPush mode = with_phy(11);
  mode.filter.has_mode = true;
  SetRawEnum(&mode.filter.mode, 9);  // unknown mode: the 3D filter, as for FILTER_MODE_UNSPECIFIED
  ASSERT_EQ(PushConfig(mode).result, uwb_v1_ConfigResult_CONFIG_RESULT_APPLIED);
  EXPECT_EQ(board_->config().filter.mode, FilterMode::k3D);
  EXPECT_EQ(board_->config().revision, 11u);

  EXPECT_EQ(SendCommand(uwb_v1_CommandType_COMMAND_TYPE_UNSPECIFIED).result, uwb_v1_CommandResult_COMMAND_RESULT_UNSUPPORTED);
  uwb_v1_DownlinkMessage cmd = uwb_v1_DownlinkMessage_init_zero;
  cmd.which_item = uwb_v1_DownlinkMessage_command_tag;
  cmd.item.command.command_id = 99;
  SetRawEnum(&cmd.item.command.type, 4242);
  SendDownlink(cmd);
  Advance(15 * kMs);
  bool acked = false;
  for (const auto& u : Uplinks()) {
    if (u.which_item != uwb_v1_UplinkMessage_command_ack_tag) continue;
    acked = true;
    EXPECT_EQ(u.item.command_ack.command_id, 99u);
    EXPECT_EQ(u.item.command_ack.result, uwb_v1_CommandResult_COMMAND_RESULT_UNSUPPORTED);
  }
  EXPECT_TRUE(acked);
}

TEST_F(BoardTest, ConfigPushTornByPowerLossKeepsTheLastGoodConfig) {
  Advance(10 * kMs);  // the first Hello goes out
  Uplinks();
  Welcome(0x0101);
  ASSERT_EQ(PushConfig(GoodPush(5)).result, uwb_v1_ConfigResult_CONFIG_RESULT_APPLIED);
  storage_.tear_after_bytes = 40;  // power fails in the middle of the next config write
  uwb_v1_ConfigPush next = GoodPush(6);
  next.anchors_count = 2;
  PushConfig(next);
  storage_.Repower();
  // "Power comes back": a fresh board on the same storage.
  board_ = std::make_unique<Board>(BoardPlatform{&radio_, &clock_, &storage_, &udp_, nullptr}, prov_);
  ASSERT_TRUE(board_->Boot().ok());
  EXPECT_EQ(board_->config().revision, 5u);
  EXPECT_EQ(board_->config().anchor_count, 3);
}

// A gateway endpoint the UDP layer refuses (port 0) fails Boot() with that error, instead of a board
// that boots and then never reaches anyone.
TEST_F(BoardTest, BootFailsForAGatewayEndpointTheUdpLayerRefuses) {
  BoardProvisioning bad = prov_;
  bad.gateway.port = 0;
  testing::FakeUdp udp;
  Board board(BoardPlatform{&radio_, &clock_, &storage_, &udp, nullptr}, bad);
  const Status st = board.Boot();
  EXPECT_EQ(st.code(), StatusCode::kInvalidArgument);
  EXPECT_STREQ(st.message(), "port 0");
  board_ = std::make_unique<Board>(BoardPlatform{&radio_, &clock_, &storage_, &udp_, nullptr}, prov_);
  ASSERT_TRUE(board_->Boot().ok());  // the fixture's board again, for TearDown
}

TEST_F(BoardTest, GarbageAndReplayedDatagramsAreCountedNotFatal) {
  Advance(10 * kMs);  // the first Hello goes out
  Uplinks();
  Welcome(0x0101);
  const auto replay = last_downlink_;
  udp_.inbound.push_back(replay);
  udp_.inbound.push_back({1, 2, 3});
  std::vector<uint8_t> flipped = replay;
  flipped.back() ^= 1;
  udp_.inbound.push_back(flipped);
  Advance(20 * kMs);
  EXPECT_EQ(board_->session().counters().downlink_rejected, 3u);
  EXPECT_EQ(SendCommand(uwb_v1_CommandType_COMMAND_TYPE_IDENTIFY, 100).result,
            uwb_v1_CommandResult_COMMAND_RESULT_UNSUPPORTED);  // this board has no LED
  EXPECT_EQ(SendCommand(uwb_v1_CommandType_COMMAND_TYPE_STOP_RANGING).result,
            uwb_v1_CommandResult_COMMAND_RESULT_DONE);
  EXPECT_FALSE(board_->ranging_enabled());
}

TEST_F(BoardTest, ForgedReplayedAndStaleChallengesGiveNoSession) {
  Advance(10 * kMs);  // the first Hello goes out
  Uplinks();
  const uint32_t rejected0 = board_->session().counters().downlink_rejected;
  // A Challenge for another board nonce (an older Hello, or a guess) is ignored: no proof is sent.
  HandshakeNonce other{}, g{};
  other.fill(0x5A);
  g.fill(0x11);
  udp_.inbound.push_back(ChallengeFrame(&other, &g));
  // A Challenge for our nonce by someone without the gateway's key: the board answers (it cannot
  // tell), but the proof is worthless and nothing that key seals opens at the board.
  HandshakeNonce forged_gateway{};
  forged_gateway.fill(0x22);
  udp_.inbound.push_back(ChallengeFrame(&board_nonce_, &forged_gateway));
  Advance(20 * kMs);
  expected_unopened_ = 1;  // the proof for the forged Challenge
  const size_t sent_before = udp_.sent.size();
  EXPECT_EQ(board_->session().counters().downlink_rejected, rejected0 + 1);
  EXPECT_EQ(board_->session().counters().challenges, 1u);
  EXPECT_FALSE(board_->session().in_session());
  // The real gateway's Challenge still works, and a replay of it makes no second candidate.
  Challenge();
  EXPECT_EQ(proofs_, 1);
  udp_.inbound.push_back(last_challenge_);
  Advance(20 * kMs);
  EXPECT_EQ(board_->session().counters().challenges, 2u);
  EXPECT_EQ(udp_.sent.size(), sent_before + 1) << "one proof, for the real Challenge only";
  Welcome(0x0101);
  EXPECT_TRUE(board_->session().welcomed());
  EXPECT_EQ(board_->session().counters().sessions, 1u);
}

TEST_F(BoardTest, HelloRequestGivesOneHelloAndTheOldSessionStaysUntilANewOneIsProven) {
  Advance(10 * kMs);
  Uplinks();
  Welcome(0x0101);
  ASSERT_TRUE(board_->session().welcomed());
  Advance(2000 * kMs);
  Uplinks();
  const auto old_downlink = last_downlink_;
  // "Say Hello" (unauthenticated) three times: one Hello, and the board still takes commands in
  // its current session meanwhile.
  for (int i = 0; i < 3; ++i) udp_.inbound.push_back(ChallengeFrame(nullptr, nullptr));
  Advance(20 * kMs);
  int hellos = 0;
  Uplinks(&hellos);
  EXPECT_EQ(hellos, 1);
  EXPECT_EQ(board_->session().counters().hello_requests, 3u);
  EXPECT_TRUE(board_->session().in_session());
  // Complete the new handshake: frames of the old session no longer open.
  Welcome(0x0101);
  EXPECT_EQ(board_->session().counters().sessions, 2u);
  const uint32_t rejected = board_->session().counters().downlink_rejected;
  udp_.inbound.push_back(old_downlink);
  Advance(20 * kMs);
  EXPECT_EQ(board_->session().counters().downlink_rejected, rejected + 1);
  EXPECT_EQ(SendCommand(uwb_v1_CommandType_COMMAND_TYPE_STOP_RANGING).result,
            uwb_v1_CommandResult_COMMAND_RESULT_DONE);
}

// A TagSchedule gives the tag its own slot, rate and anchors: acked APPLIED with its sequence, the
// polls then go out only in slot 1 of the superframes k with k % 4 == 2, naming the listed anchors
// in the listed order.
TEST_F(BoardTest, TagScheduleIsAckedAndTheTagRangesInItsSlotAtItsRateWithItsAnchors) {
  EnrollAndConfigure();
  // Before: slot 2 (10 ms) of every superframe, the whole table.
  std::vector<Poll> polls = PollsFor(500 * kMs);
  ASSERT_GE(polls.size(), 4u);
  for (const Poll& p : polls) {
    EXPECT_EQ(p.t_ns % (100 * kMs), 10 * kMs);
    EXPECT_EQ(p.anchors, (std::vector<uint16_t>{2, 3, 4}));
  }

  const uwb_v1_TagScheduleAck ack = SendTagSchedule(Schedule(5, 1, 1, 4, 2, {4, 2}));
  EXPECT_EQ(ack.sequence, 1u);
  EXPECT_EQ(ack.result, uwb_v1_ConfigResult_CONFIG_RESULT_APPLIED);
  EXPECT_STREQ(ack.error_detail, "");
  EXPECT_TRUE(board_->tag().has_tag_schedule());
  EXPECT_EQ(board_->counters().tag_schedules_applied, 1u);
  EXPECT_EQ(board_->session().counters().tag_schedules, 1u);
  EXPECT_EQ(board_->config().revision, 5u) << "no new site revision";

  polls = PollsFor(2000 * kMs);
  ASSERT_EQ(polls.size(), 5u) << "one round every 4 superframes of 100 ms";
  for (const Poll& p : polls) {
    EXPECT_EQ((p.t_ns / (100 * kMs)) % 4, 2) << p.t_ns;
    EXPECT_EQ(p.t_ns % (100 * kMs), 5 * kMs) << p.t_ns;
    EXPECT_EQ(p.anchors, (std::vector<uint16_t>{4, 2})) << "the listed anchors, in order";
  }
}

TEST_F(BoardTest, StaleTagSchedulesAreRefusedAndARetransmissionIsAckedAgain) {
  EnrollAndConfigure();
  ASSERT_EQ(SendTagSchedule(Schedule(5, 10, 1, 2, 1, {3})).result, uwb_v1_ConfigResult_CONFIG_RESULT_APPLIED);

  uwb_v1_TagScheduleAck ack = SendTagSchedule(Schedule(5, 9, 0, 1, 0, {2}));
  EXPECT_EQ(ack.sequence, 9u);
  EXPECT_EQ(ack.result, uwb_v1_ConfigResult_CONFIG_RESULT_STALE);
  EXPECT_STREQ(ack.error_detail, "sequence: older than the applied one");

  ack = SendTagSchedule(Schedule(4, 11, 0, 1, 0, {2}));
  EXPECT_EQ(ack.result, uwb_v1_ConfigResult_CONFIG_RESULT_STALE);
  EXPECT_STREQ(ack.error_detail, "config_revision: not the running config");
  ack = SendTagSchedule(Schedule(6, 11, 0, 1, 0, {2}));
  EXPECT_EQ(ack.result, uwb_v1_ConfigResult_CONFIG_RESULT_STALE) << "a revision the tag does not run yet";

  // The same sequence again (its ack was lost): acked, not re-applied; with other contents: STALE.
  ack = SendTagSchedule(Schedule(5, 10, 1, 2, 1, {3}));
  EXPECT_EQ(ack.result, uwb_v1_ConfigResult_CONFIG_RESULT_APPLIED);
  ack = SendTagSchedule(Schedule(5, 10, 1, 2, 1, {2}));
  EXPECT_EQ(ack.result, uwb_v1_ConfigResult_CONFIG_RESULT_STALE);
  EXPECT_STREQ(ack.error_detail, "sequence: reused for another schedule");

  EXPECT_EQ(board_->counters().tag_schedules_applied, 1u);
  EXPECT_EQ(board_->counters().tag_schedules_refused, 4u);
  EXPECT_EQ(board_->tag().tag_schedule().sequence, 10u);
  for (const Poll& p : PollsFor(1000 * kMs)) {
    EXPECT_EQ((p.t_ns / (100 * kMs)) % 2, 1);
    EXPECT_EQ(p.anchors, (std::vector<uint16_t>{3}));
  }
  // A newer one applies.
  EXPECT_EQ(SendTagSchedule(Schedule(5, 11, 3, 1, 0, {2, 3})).result, uwb_v1_ConfigResult_CONFIG_RESULT_APPLIED);
  for (const Poll& p : PollsFor(500 * kMs)) {
    EXPECT_EQ(p.t_ns % (100 * kMs), 15 * kMs);
    EXPECT_EQ(p.anchors, (std::vector<uint16_t>{2, 3}));
  }
}

TEST_F(BoardTest, AnInvalidTagScheduleIsRefusedNamingTheFieldAndThePreviousOneStays) {
  EnrollAndConfigure();
  ASSERT_EQ(SendTagSchedule(Schedule(5, 1, 1, 2, 0, {3, 4})).result, uwb_v1_ConfigResult_CONFIG_RESULT_APPLIED);
  struct Case {
    uwb_v1_TagSchedule t;
    const char* detail;
  };
  std::vector<Case> cases = {
      {Schedule(5, 2, 4, 1, 0, {2}), "schedule.slot_index: >= slot_count"},
      {Schedule(5, 3, 0, 0, 0, {2}), "schedule.frame_divider: must be 1..100"},
      {Schedule(5, 4, 0, 101, 0, {2}), "schedule.frame_divider: must be 1..100"},
      {Schedule(5, 5, 0, 4, 4, {2}), "schedule.frame_offset: must be < frame_divider"},
      {Schedule(5, 6, 0, 1, 0, {2, 9}), "anchors.id: not in the anchor table"},
      {Schedule(5, 7, 0, 1, 0, {2, 3, 2}), "anchors.id: duplicate"},
  };
  cases.push_back({Schedule(5, 8, 0, 1, 0, {2}), "schedule.slot_length_us: slots exceed the superframe"});
  cases.back().t.schedule.slot_length_us = 25001;
  for (const Case& c : cases) {
    const uwb_v1_TagScheduleAck ack = SendTagSchedule(c.t);
    EXPECT_EQ(ack.sequence, c.t.sequence);
    EXPECT_EQ(ack.result, uwb_v1_ConfigResult_CONFIG_RESULT_INVALID) << c.detail;
    EXPECT_STREQ(ack.error_detail, c.detail);
  }
  EXPECT_EQ(board_->counters().tag_schedules_refused, cases.size());
  EXPECT_EQ(board_->tag().tag_schedule().sequence, 1u);
  for (const Poll& p : PollsFor(600 * kMs)) {
    EXPECT_EQ((p.t_ns / (100 * kMs)) % 2, 0);
    EXPECT_EQ(p.anchors, (std::vector<uint16_t>{3, 4}));
  }
}

// RAM only: a retransmitted ConfigPush keeps the tag schedule, a new revision and a reboot drop it
// (the tag ranges as its ConfigPush says again).
TEST_F(BoardTest, TagScheduleIsDroppedByANewRevisionAndByAReboot) {
  EnrollAndConfigure();
  ASSERT_EQ(SendTagSchedule(Schedule(5, 7, 0, 2, 1, {4})).result, uwb_v1_ConfigResult_CONFIG_RESULT_APPLIED);
  ASSERT_EQ(PushConfig(GoodPush(5)).result, uwb_v1_ConfigResult_CONFIG_RESULT_APPLIED);  // retransmission
  EXPECT_TRUE(board_->tag().has_tag_schedule());
  for (const Poll& p : PollsFor(400 * kMs)) EXPECT_EQ(p.anchors, (std::vector<uint16_t>{4}));

  ASSERT_EQ(PushConfig(GoodPush(6)).result, uwb_v1_ConfigResult_CONFIG_RESULT_APPLIED);
  EXPECT_FALSE(board_->tag().has_tag_schedule());
  std::vector<Poll> polls = PollsFor(400 * kMs);
  ASSERT_GE(polls.size(), 3u);
  for (const Poll& p : polls) {
    EXPECT_EQ(p.t_ns % (100 * kMs), 10 * kMs) << "the ConfigPush's slot 2, every superframe";
    EXPECT_EQ(p.anchors, (std::vector<uint16_t>{2, 3, 4}));
  }
  EXPECT_EQ(SendTagSchedule(Schedule(5, 8, 0, 2, 1, {4})).result, uwb_v1_ConfigResult_CONFIG_RESULT_STALE);
  // Sequences start over with the new revision.
  ASSERT_EQ(SendTagSchedule(Schedule(6, 1, 3, 1, 0, {3})).result, uwb_v1_ConfigResult_CONFIG_RESULT_APPLIED);
  for (const Poll& p : PollsFor(300 * kMs)) EXPECT_EQ(p.anchors, (std::vector<uint16_t>{3}));

  ASSERT_EQ(SendCommand(uwb_v1_CommandType_COMMAND_TYPE_REBOOT).result, uwb_v1_CommandResult_COMMAND_RESULT_DONE);
  Advance(20 * kMs);
  EXPECT_EQ(board_->counters().boots, 2u);
  EXPECT_EQ(board_->config().revision, 6u);
  EXPECT_FALSE(board_->tag().has_tag_schedule());
  polls = PollsFor(400 * kMs);
  ASSERT_GE(polls.size(), 3u);
  for (const Poll& p : polls) {
    EXPECT_EQ(p.t_ns % (100 * kMs), 10 * kMs);
    EXPECT_EQ(p.anchors, (std::vector<uint16_t>{2, 3, 4}));
  }
}

// A tag schedule that arrives while a round runs takes effect after it, never mid-round.
TEST_F(BoardTest, TagScheduleDuringARoundAppliesAfterIt) {
  EnrollAndConfigure();
  const int64_t slot = NextSlotStartNs(board_->config().schedule, clock_.now_ns + 1);
  clock_.AdvanceTo(slot);
  ASSERT_TRUE(board_->tag().ranging().busy());
  uwb_v1_DownlinkMessage m = uwb_v1_DownlinkMessage_init_zero;
  m.which_item = uwb_v1_DownlinkMessage_tag_schedule_tag;
  m.item.tag_schedule = Schedule(5, 1, 3, 1, 0, {2});
  SendDownlink(m);
  const size_t sent = radio_.sent.size();
  Advance(kMs);  // the service poll reads it; the round is still waiting for responses
  ASSERT_TRUE(board_->tag().ranging().busy());
  EXPECT_FALSE(board_->tag().has_tag_schedule()) << "applied mid-round";
  EXPECT_EQ(radio_.sent.size(), sent);
  std::vector<Poll> polls = PollsFor(500 * kMs);
  EXPECT_TRUE(board_->tag().has_tag_schedule());
  ASSERT_GE(polls.size(), 4u);
  for (const Poll& p : polls) {
    EXPECT_EQ(p.t_ns % (100 * kMs), 15 * kMs);
    EXPECT_EQ(p.anchors, (std::vector<uint16_t>{2}));
  }
}

// Discovery rotation: with the whole table (no tag schedule, or one with an empty set) and more
// anchors than the slot fits, a tag that hears nobody polls every anchor of the table in turn.
TEST_F(BoardTest, DiscoveryRotatesThroughTheWholeTable) {
  Advance(10 * kMs);
  Uplinks();
  Welcome(0x0101);
  uwb_v1_ConfigPush p = GoodPush(5);
  p.anchors_count = 12;
  for (uint32_t i = 0; i < 12; ++i) p.anchors[i] = uwb_v1_AnchorConfig{0x0200 + i, float(3 * i), 1, 2.5f, 16385, 0};
  p.schedule.slot_length_us = 1500;  // one-to-many: 3 anchors per round
  ASSERT_EQ(MaxAnchorsForSlot(RangingMethod::kOneToManyDsTwr, TwrTiming{}, 1500), 3u);
  ASSERT_EQ(PushConfig(p).result, uwb_v1_ConfigResult_CONFIG_RESULT_APPLIED);
  auto covers_all = [](const std::vector<Poll>& polls, size_t rounds) {
    std::vector<int> count(12, 0);
    for (size_t r = 0; r < rounds && r < polls.size(); ++r) {
      EXPECT_EQ(polls[r].anchors.size(), 3u);
      for (uint16_t a : polls[r].anchors) {
        EXPECT_GE(a, 0x0200);
        EXPECT_LT(a, 0x020C);
        if (a >= 0x0200 && a < 0x020C) ++count[a - 0x0200];
      }
    }
    for (size_t i = 0; i < 12; ++i) EXPECT_GE(count[i], 1) << "anchor 0x" << std::hex << (0x0200 + i) << " never polled";
  };
  // 12 anchors, 3 places, the choice moves every second round: all within 2 x 12 / 3 = 8 rounds.
  std::vector<Poll> polls = PollsFor(900 * kMs);
  ASSERT_GE(polls.size(), 8u);
  covers_all(polls, 8);
  // The same through a TagSchedule with an empty set, in its own slot and rate.
  uwb_v1_TagSchedule t = Schedule(5, 1, 2, 2, 0, {});
  t.schedule.slot_length_us = 1500;
  ASSERT_EQ(SendTagSchedule(t).result, uwb_v1_ConfigResult_CONFIG_RESULT_APPLIED);
  polls = PollsFor(1700 * kMs);
  ASSERT_GE(polls.size(), 8u);
  for (const Poll& q : polls) {
    EXPECT_EQ((q.t_ns / (100 * kMs)) % 2, 0);
    EXPECT_EQ(q.t_ns % (100 * kMs), 3 * kMs) << "slot 2 of 1.5 ms";
  }
  covers_all(polls, 8);
}

TEST_F(BoardTest, AnAnchorAnswersATagScheduleUnsupported) {
  prov_.is_anchor = true;
  board_ = std::make_unique<Board>(BoardPlatform{&radio_, &clock_, &storage_, &udp_, nullptr}, prov_);
  ASSERT_TRUE(board_->Boot().ok());
  EnrollAndConfigure();
  const uwb_v1_TagScheduleAck ack = SendTagSchedule(Schedule(5, 1, 1, 1, 0, {2}));
  EXPECT_EQ(ack.sequence, 1u);
  EXPECT_EQ(ack.result, uwb_v1_ConfigResult_CONFIG_RESULT_UNSUPPORTED);
  EXPECT_STREQ(ack.error_detail, "role: an anchor has no tag schedule");
}

// BoardSettings (issue 13): a tag's own antenna delay reaches its radio (TX and RX) and its TWR
// timestamps, is acked with the sequence, and is read back from storage after a reboot.
TEST_F(BoardTest, BoardSettingsSetTheTagsDelayAreAckedAndSurviveAReboot) {
  EnrollAndConfigure();
  ASSERT_EQ(radio_.tx_antd, 16385);  // provisioned
  ASSERT_EQ(board_->tag().ranging().settings().tx_antenna_delay_ticks, 16385);
  uwb_v1_BoardSettingsAck ack = SendBoardSettings(3, 16421);
  EXPECT_EQ(ack.sequence, 3u);
  EXPECT_EQ(ack.result, uwb_v1_ConfigResult_CONFIG_RESULT_APPLIED);
  EXPECT_STREQ(ack.error_detail, "");
  EXPECT_EQ(radio_.tx_antd, 16421);
  EXPECT_EQ(radio_.rx_antd, 16421);
  EXPECT_EQ(board_->tag().ranging().settings().tx_antenna_delay_ticks, 16421);
  EXPECT_EQ(board_->board_settings().sequence, 3u);
  EXPECT_EQ(board_->counters().board_settings_applied, 1u);
  // The tag keeps ranging with its config after the change.
  EXPECT_GE(PollsFor(300 * kMs).size(), 2u);

  radio_.tx_antd = radio_.rx_antd = 0;  // the reboot must set them again
  ASSERT_EQ(SendCommand(uwb_v1_CommandType_COMMAND_TYPE_REBOOT).result, uwb_v1_CommandResult_COMMAND_RESULT_DONE);
  Advance(20 * kMs);
  EXPECT_EQ(board_->counters().boots, 2u);
  EXPECT_EQ(board_->board_settings().sequence, 3u);
  EXPECT_EQ(board_->board_settings().antenna_delay_ticks, 16421);
  EXPECT_EQ(radio_.tx_antd, 16421) << "the stored delay is on the radio after the reboot";
  EXPECT_EQ(radio_.rx_antd, 16421);
  // A fresh board on the same storage ("power comes back") reads it too.
  board_ = std::make_unique<Board>(BoardPlatform{&radio_, &clock_, &storage_, &udp_, nullptr}, prov_);
  ASSERT_TRUE(board_->Boot().ok());
  EXPECT_EQ(board_->board_settings().antenna_delay_ticks, 16421);
}

TEST_F(BoardTest, BadStaleAndRetransmittedBoardSettings) {
  EnrollAndConfigure();
  ASSERT_EQ(SendBoardSettings(5, 16400).result, uwb_v1_ConfigResult_CONFIG_RESULT_APPLIED);
  uwb_v1_BoardSettingsAck ack = SendBoardSettings(6, 70000);
  EXPECT_EQ(ack.sequence, 6u);
  EXPECT_EQ(ack.result, uwb_v1_ConfigResult_CONFIG_RESULT_INVALID);
  EXPECT_STREQ(ack.error_detail, "antenna_delay_ticks: above 65535");
  ack = SendBoardSettings(0, 16390);
  EXPECT_EQ(ack.result, uwb_v1_ConfigResult_CONFIG_RESULT_INVALID);
  EXPECT_STREQ(ack.error_detail, "sequence: must be >= 1");
  ack = SendBoardSettings(4, 16390);
  EXPECT_EQ(ack.result, uwb_v1_ConfigResult_CONFIG_RESULT_STALE);
  EXPECT_STREQ(ack.error_detail, "sequence: older than the stored one");
  ack = SendBoardSettings(5, 16390);
  EXPECT_EQ(ack.result, uwb_v1_ConfigResult_CONFIG_RESULT_STALE);
  EXPECT_STREQ(ack.error_detail, "sequence: reused for another delay");
  EXPECT_EQ(radio_.tx_antd, 16400) << "a refused BoardSettings changes nothing";
  EXPECT_EQ(board_->counters().board_settings_refused, 4u);
  // Its ack lost: the same one again is acked APPLIED, not counted again.
  EXPECT_EQ(SendBoardSettings(5, 16400).result, uwb_v1_ConfigResult_CONFIG_RESULT_APPLIED);
  EXPECT_EQ(board_->counters().board_settings_applied, 1u);
  // 0 means the board default.
  EXPECT_EQ(SendBoardSettings(7, 0).result, uwb_v1_ConfigResult_CONFIG_RESULT_APPLIED);
  EXPECT_EQ(radio_.tx_antd, kDefaultAntennaDelayTicks);
  // A write that fails (power lost) is refused and the previous settings stay.
  storage_.tear_after_bytes = 0;
  ack = SendBoardSettings(8, 16500);
  storage_.Repower();
  EXPECT_EQ(ack.result, uwb_v1_ConfigResult_CONFIG_RESULT_UNSUPPORTED);
  EXPECT_STREQ(ack.error_detail, "storage: the settings could not be saved");
  EXPECT_EQ(board_->board_settings().sequence, 7u);
  EXPECT_EQ(radio_.tx_antd, kDefaultAntennaDelayTicks);
}

// Arriving while a round runs, the delay reaches the radio after the round, never mid-exchange.
TEST_F(BoardTest, BoardSettingsDuringARoundApplyAfterIt) {
  EnrollAndConfigure();
  const int64_t slot = NextSlotStartNs(board_->config().schedule, clock_.now_ns + 1);
  clock_.AdvanceTo(slot - kMs);
  ASSERT_FALSE(board_->tag().ranging().busy());
  uwb_v1_DownlinkMessage m = uwb_v1_DownlinkMessage_init_zero;
  m.which_item = uwb_v1_DownlinkMessage_board_settings_tag;
  m.item.board_settings = uwb_v1_BoardSettings{1, 16450};
  SendDownlink(m);
  // At the slot start the round begins, then the service poll (every 10 ms, in phase with the
  // slots here) reads the downlink while the round waits for its responses.
  clock_.AdvanceTo(slot);
  ASSERT_TRUE(board_->tag().ranging().busy());
  ASSERT_EQ(board_->board_settings().sequence, 1u) << "persisted and acked at once";
  EXPECT_EQ(radio_.tx_antd, 16385) << "applied mid-round";
  EXPECT_EQ(board_->tag().ranging().settings().tx_antenna_delay_ticks, 16385);
  PollsFor(200 * kMs);
  EXPECT_EQ(radio_.tx_antd, 16450);
  EXPECT_EQ(board_->tag().ranging().settings().tx_antenna_delay_ticks, 16450);
}

TEST_F(BoardTest, AnAnchorAnswersBoardSettingsUnsupported) {
  prov_.is_anchor = true;
  board_ = std::make_unique<Board>(BoardPlatform{&radio_, &clock_, &storage_, &udp_, nullptr}, prov_);
  ASSERT_TRUE(board_->Boot().ok());
  EnrollAndConfigure();
  const uwb_v1_BoardSettingsAck ack = SendBoardSettings(1, 16400);
  EXPECT_EQ(ack.result, uwb_v1_ConfigResult_CONFIG_RESULT_UNSUPPORTED);
  EXPECT_STREQ(ack.error_detail, "role: an anchor takes its delay from its anchor table entry");
}

TEST(Tdma, SlotsRepeatEverySuperframe) {
  TdmaSchedule s;
  s.superframe_period_us = 100000;
  s.slot_count = 10;
  s.slot_index = 3;
  s.slot_length_us = 10000;
  EXPECT_EQ(NextSlotStartNs(s, 0), 30 * kMs);
  EXPECT_EQ(NextSlotStartNs(s, 30 * kMs), 30 * kMs);
  EXPECT_EQ(NextSlotStartNs(s, 30 * kMs + 1), 130 * kMs);
  EXPECT_TRUE(InsideOwnSlot(s, 130 * kMs, 10 * kMs));
  EXPECT_FALSE(InsideOwnSlot(s, 135 * kMs, 6 * kMs));
  EXPECT_FALSE(InsideOwnSlot(s, 120 * kMs, 1 * kMs));
}

}  // namespace
}  // namespace uwb

namespace uwb {
namespace {

// The board's side of a firmware update end to end: OtaOffer / OtaChunk / OTA_APPLY over the real
// session, a platform reset that runs the boot loader (BootLoaderSelect) and a new Board, the
// trial's health check from the board's own signals.
class TestReset final : public hal::Reset {
 public:
  void RequestReset() override { ++requests; }
  int requests = 0;
};

class BoardOtaTest : public BoardTest {
 protected:
  void SetUp() override {
    ASSERT_TRUE(ProtocolInit().ok());
    ASSERT_TRUE(GenerateKeyPair(&gateway_).ok());
    ASSERT_TRUE(ota::GenerateReleaseKey(&release_pub_, &release_sec_).ok());
    prov_.device_id = kDevice;
    prov_.is_anchor = true;
    prov_.has_gateway = true;
    prov_.gateway_public_key = gateway_.public_key;
    prov_.gateway.port = 7710;
    prov_.release_keys[0] = release_pub_;
    prov_.release_key_count = 1;
    // The image: a signed header and a 4000-byte payload.
    payload_.resize(4000);
    for (size_t i = 0; i < payload_.size(); ++i) payload_[i] = uint8_t(i * 31 + 7);
    header_.hardware_revision = 1;
    header_.security_version = 2;
    header_.version = {1, 2, 3};
    header_.payload_size = uint32_t(payload_.size());
    ota::ImagePayloadHasher hasher;
    hasher.Update(payload_);
    header_.payload_sha256 = hasher.Finish();
    ASSERT_TRUE(ota::SignImageHeader(&header_, release_sec_).ok());
    const ota::HeaderBytes hb = ota::EncodeImageHeader(header_);
    file_.assign(hb.begin(), hb.end());
    file_.insert(file_.end(), payload_.begin(), payload_.end());
    platform_ = BoardPlatform{&radio_, &clock_, &storage_, &udp_, nullptr, &flash_, nullptr, nullptr, &reset_};
    board_ = std::make_unique<Board>(platform_, prov_);
    ASSERT_TRUE(board_->Boot().ok());
  }

  // What a reset does: the boot loader picks the slot, the firmware starts again from scratch.
  void DoReset() {
    ASSERT_EQ(reset_.requests, 1);
    reset_.requests = 0;
    BootLoaderSelect(&storage_, kBootControlStorageOffset, &flash_);
    flash_.Reboot();
    board_ = std::make_unique<Board>(platform_, prov_);
    ASSERT_TRUE(board_->Boot().ok());
  }

  std::vector<uwb_v1_UplinkMessage> Collect(std::vector<uwb_v1_UplinkMessage>* all, std::string* hello_version) {
    auto up = Uplinks();
    for (const auto& u : up) {
      if (u.which_item == uwb_v1_UplinkMessage_hello_tag && hello_version) *hello_version = u.item.hello.firmware_version;
      all->push_back(u);
    }
    return up;
  }

  static std::vector<uwb_v1_OtaStatus> Statuses(const std::vector<uwb_v1_UplinkMessage>& all) {
    std::vector<uwb_v1_OtaStatus> s;
    for (const auto& u : all) {
      if (u.which_item == uwb_v1_UplinkMessage_ota_status_tag) s.push_back(u.item.ota_status);
    }
    return s;
  }

  // Enrolled as anchor 2 with GoodPush(5); returns the Hello's firmware version.
  std::string Enroll(std::vector<uwb_v1_UplinkMessage>* all) {
    std::string version;
    Advance(10 * kMs);
    Collect(all, &version);
    Welcome(2);
    Advance(20 * kMs);
    Collect(all, nullptr);
    return version;
  }

  // Offers the image and serves every OtaChunkRequest (one chunk per datagram) until READY.
  void Download(std::vector<uwb_v1_UplinkMessage>* all) {
    uwb_v1_DownlinkMessage m = uwb_v1_DownlinkMessage_init_zero;
    m.which_item = uwb_v1_DownlinkMessage_ota_offer_tag;
    uwb_v1_OtaOffer& o = m.item.ota_offer;
    std::strcpy(o.version, "1.2.3");
    o.size_bytes = uint32_t(file_.size());
    std::memcpy(o.sha256, header_.payload_sha256.data(), 32);
    o.chunk_size = 512;
    o.which_source = uwb_v1_OtaOffer_from_gateway_tag;
    o.source.from_gateway = true;
    o.image_id = 42;
    o.header.size = 160;
    std::memcpy(o.header.bytes, file_.data(), 160);
    o.window_chunks = 4;
    o.window_timeout_ms = 1000;
    SendDownlink(m);
    for (int step = 0; step < 50 && board_->ota().state() != uwb_v1_OtaState_OTA_STATE_READY; ++step) {
      Advance(20 * kMs);
      for (const auto& u : Collect(all, nullptr)) {
        if (u.which_item != uwb_v1_UplinkMessage_ota_chunk_request_tag) continue;
        const uwb_v1_OtaChunkRequest& r = u.item.ota_chunk_request;
        EXPECT_EQ(r.image_id, 42u);
        for (uint32_t off = r.offset; off < r.offset + r.length; off += 512) {
          uwb_v1_DownlinkMessage c = uwb_v1_DownlinkMessage_init_zero;
          c.which_item = uwb_v1_DownlinkMessage_ota_chunk_tag;
          c.item.ota_chunk.image_id = 42;
          c.item.ota_chunk.offset = off;
          const uint32_t n = std::min<uint32_t>(512, r.offset + r.length - off);
          c.item.ota_chunk.data.size = uint16_t(n);
          std::memcpy(c.item.ota_chunk.data.bytes, file_.data() + off, n);
          SendDownlink(c);
        }
      }
    }
    Advance(20 * kMs);
    Collect(all, nullptr);
  }

  // Applied and rebooted onto the trial image, enrolled again.
  void ApplyAndBootTrial(std::vector<uwb_v1_UplinkMessage>* all) {
    EXPECT_EQ(SendCommand(uwb_v1_CommandType_COMMAND_TYPE_OTA_APPLY, 100).result, uwb_v1_CommandResult_COMMAND_RESULT_DONE);
    Advance(200 * kMs);
    DoReset();
    EXPECT_EQ(flash_.RunningSlot(), 1);
    EXPECT_EQ(Enroll(all), "1.2.3");  // the Hello names the booted image's version
    EXPECT_EQ(board_->ota().state(), uwb_v1_OtaState_OTA_STATE_TRIAL);
    ASSERT_FALSE(Statuses(*all).empty());
    EXPECT_EQ(Statuses(*all).back().state, uwb_v1_OtaState_OTA_STATE_TRIAL);
    EXPECT_STREQ(Statuses(*all).back().running_version, "1.2.3");
  }

  void ReceivePoll() {
    PollPayload p;
    p.round = 1;
    p.flags = kPollFlagDoubleSided;
    p.first_reply_us = 400;
    std::array<uint8_t, 128> buf{};
    const size_t n = EncodePoll(MacHeader{1, 0xDECA, 2, 0x0101}, p, buf).value();
    radio_.SetRxFrame({buf.begin(), buf.begin() + long(n)}, 50'000'000);
    radio_.now_ticks = 50'000'000 + UsToDeviceTicks(60);
    radio_.Deliver(hal::RadioEvent::kPacketReceived);
  }

  testing::PowerRail rail_;
  testing::TearingFlash flash_{16 * 1024, &rail_};
  TestReset reset_;
  BoardPlatform platform_;
  ota::ReleasePublicKey release_pub_{};
  ota::ReleaseSecretKey release_sec_{};
  ota::ImageHeader header_;
  std::vector<uint8_t> payload_, file_;
};

TEST_F(BoardOtaTest, UpdateOverTheSessionPassesTheHealthCheckAndIsConfirmed) {
  std::vector<uwb_v1_UplinkMessage> all;
  EXPECT_EQ(Enroll(&all), "0.1.0");  // the factory image
  Download(&all);
  ASSERT_EQ(board_->ota().state(), uwb_v1_OtaState_OTA_STATE_READY);
  EXPECT_EQ(Statuses(all).back().state, uwb_v1_OtaState_OTA_STATE_READY);
  EXPECT_TRUE(std::equal(file_.begin(), file_.end(), flash_.slots[1].begin()));
  ApplyAndBootTrial(&all);
  // Session up; the config acked (the gateway re-pushes it to a board on TRIAL); a poll answered.
  EXPECT_EQ(PushConfig(GoodPush(5)).result, uwb_v1_ConfigResult_CONFIG_RESULT_APPLIED);
  Advance(20 * kMs);
  EXPECT_EQ(board_->ota().state(), uwb_v1_OtaState_OTA_STATE_TRIAL) << "not yet: no poll answered";
  ReceivePoll();
  Advance(20 * kMs);
  Collect(&all, nullptr);
  EXPECT_EQ(board_->ota().state(), uwb_v1_OtaState_OTA_STATE_APPLIED);
  EXPECT_EQ(Statuses(all).back().state, uwb_v1_OtaState_OTA_STATE_APPLIED);
  EXPECT_EQ(Statuses(all).back().image_id, 42u);
  EXPECT_EQ(board_->ota().boot_record().min_security_version, 2u);
  EXPECT_EQ(board_->ota().boot_record().confirmed_slot, 1);
}

TEST_F(BoardOtaTest, TrialWithoutRangingRollsBackAfterTheHealthCheckTime) {
  std::vector<uwb_v1_UplinkMessage> all;
  Enroll(&all);
  Download(&all);
  ApplyAndBootTrial(&all);
  EXPECT_EQ(PushConfig(GoodPush(5)).result, uwb_v1_ConfigResult_CONFIG_RESULT_APPLIED);
  Advance(29'000 * kMs);
  EXPECT_EQ(reset_.requests, 0);
  Advance(1'500 * kMs);  // 30 s after boot, never a poll answered
  DoReset();
  EXPECT_EQ(flash_.RunningSlot(), 0);
  all.clear();
  EXPECT_EQ(Enroll(&all), "0.1.0");
  ASSERT_FALSE(Statuses(all).empty());
  EXPECT_EQ(Statuses(all).back().state, uwb_v1_OtaState_OTA_STATE_ROLLED_BACK);
  EXPECT_EQ(Statuses(all).back().error, uwb_v1_OtaError_OTA_ERROR_HEALTH_CHECK);
  EXPECT_STREQ(Statuses(all).back().image_version, "1.2.3");
  EXPECT_STREQ(Statuses(all).back().running_version, "0.1.0");
}

TEST_F(BoardOtaTest, ApplyWithoutAReadyImageIsRejected) {
  std::vector<uwb_v1_UplinkMessage> all;
  Enroll(&all);
  EXPECT_EQ(SendCommand(uwb_v1_CommandType_COMMAND_TYPE_OTA_APPLY, 0).result, uwb_v1_CommandResult_COMMAND_RESULT_REJECTED);
  Advance(100 * kMs);
  EXPECT_EQ(reset_.requests, 0);
}

}  // namespace
}  // namespace uwb
