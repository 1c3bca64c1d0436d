// FakeGateway: an in-process gateway for simulator tests that speaks the real protocol
// (core/protocol framing, nanopb payloads) over each board's SimUdp: answers every Hello with a
// Challenge, and every proven session with a Welcome (short address = the board's id) and a
// ConfigPush (ScenarioConfig, revision 3); counts what the boards report. Tests add behaviour
// through on_item and send downlinks with SendTo(). Test-only, host; not thread-safe.
#pragma once

#include <gtest/gtest.h>

#include <cstring>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <vector>

#include <pb_decode.h>
#include <pb_encode.h>

#include "core/protocol/frame_codec.h"
#include "core/protocol/frame_header.h"
#include "core/protocol/handshake.h"
#include "firmware/app/board_config.h"
#include "firmware/sim/uwbsim/sim_site.h"

namespace uwb::testing {

struct GatewayPeer {
  size_t board = 0;
  std::unique_ptr<FrameOpener> opener;
  std::unique_ptr<FrameSealer> sealer;
  std::optional<SessionKeys> pending;  // keys of the Challenge sent, until the proof
};

class FakeGateway {
 public:
  FakeGateway(sim::SimSite* site, const KeyPair& keys) : site_(site), keys_(keys) {}

  void Receive(size_t board, std::span<const uint8_t> d) {
    GatewayPeer& p = peers_[board];
    p.board = board;
    std::vector<uint8_t> payload(d.size());
    FrameHeader h;
    if (ParseFrameHeader(d, &h) == HeaderError::kNone && !h.sealed()) {
      FrameOpener hello_opener(Direction::kUplink);
      const OpenedFrame f = hello_opener.Open(d, payload);
      uwb_v1_Uplink up = uwb_v1_Uplink_init_zero;
      pb_istream_t is = pb_istream_from_buffer(payload.data(), f.payload_size);
      if (f.kind != OpenedFrame::Kind::kHello || !pb_decode(&is, uwb_v1_Uplink_fields, &up) || up.items_count == 0) {
        ++rejected;
        return;
      }
      ++hellos;
      // Every Hello is answered (a board that reset says Hello again while its old session stands).
      Challenge(p, f.header.device_id, up.items[0].item.hello);
      return;
    }
    OpenedFrame f;
    if (p.opener) f = p.opener->Open(d, payload);
    bool proven = false;
    if (!f.ok() && p.pending) {
      auto candidate = std::make_unique<FrameOpener>(Direction::kUplink);
      candidate->SetSession(h.device_id, p.pending->rx);
      f = candidate->Open(d, payload);
      if (f.ok()) {
        p.opener = std::move(candidate);
        p.sealer = std::make_unique<FrameSealer>(Direction::kDownlink, h.device_id, p.pending->tx, 1);
        p.pending.reset();
        proven = true;
      }
    }
    if (!f.ok()) {
      ++rejected;
      return;
    }
    uwb_v1_Uplink up = uwb_v1_Uplink_init_zero;
    pb_istream_t is = pb_istream_from_buffer(payload.data(), f.payload_size);
    if (!pb_decode(&is, uwb_v1_Uplink_fields, &up)) {
      ++rejected;
      return;
    }
    for (size_t i = 0; i < up.items_count; ++i) Handle(p, up.items[i], proven);
  }

  int hellos = 0, acks_applied = 0, range_reports = 0, position_reports = 0, heartbeats = 0,
      rejected = 0;

 private:
  void Challenge(GatewayPeer& p, uint64_t device_id, const uwb_v1_Hello& hello) {
    HandshakeNonces n;
    std::memcpy(n.board.data(), hello.board_nonce, kHandshakeNonceBytes);
    ASSERT_TRUE(RandomNonce(&n.gateway).ok());
    PublicKey board_key;
    std::memcpy(board_key.data(), hello.public_key, 32);
    SessionKeys k;
    ASSERT_TRUE(GatewayHandshakeKeys(keys_, board_key, n, &k).ok());
    p.pending = k;
    auto d = std::make_unique<uwb_v1_Downlink>();
    *d = uwb_v1_Downlink_init_zero;
    d->items_count = 1;
    d->items[0].which_item = uwb_v1_DownlinkMessage_challenge_tag;
    d->items[0].item.challenge.board_nonce.size = kHandshakeNonceBytes;
    std::memcpy(d->items[0].item.challenge.board_nonce.bytes, n.board.data(), kHandshakeNonceBytes);
    d->items[0].item.challenge.gateway_nonce.size = kHandshakeNonceBytes;
    std::memcpy(d->items[0].item.challenge.gateway_nonce.bytes, n.gateway.data(), kHandshakeNonceBytes);
    std::vector<uint8_t> payload(kMaxDatagramBytes), frame(kMaxDatagramBytes);
    pb_ostream_t os = pb_ostream_from_buffer(payload.data(), payload.size());
    ASSERT_TRUE(pb_encode(&os, uwb_v1_Downlink_fields, d.get()));
    const Result<size_t> len =
        EncodeChallengeFrame(device_id, std::span<const uint8_t>(payload.data(), os.bytes_written), frame);
    ASSERT_TRUE(len.ok());
    site_->platform(p.board).udp.Deliver(std::span<const uint8_t>(frame.data(), len.value()));
  }

  void Handle(GatewayPeer& p, const uwb_v1_UplinkMessage& m, bool proven) {
    switch (m.which_item) {
      case uwb_v1_UplinkMessage_hello_tag: {
        if (!proven) return;  // a proof repeated, or Hellos still in flight
        sim::Board& b = site_->platform(p.board);
        uwb_v1_DownlinkMessage w = uwb_v1_DownlinkMessage_init_zero;
        w.which_item = uwb_v1_DownlinkMessage_welcome_tag;
        w.item.welcome.result = uwb_v1_EnrollmentResult_ENROLLMENT_RESULT_ACCEPTED;
        w.item.welcome.short_address = b.id();
        uwb_v1_DownlinkMessage c = uwb_v1_DownlinkMessage_init_zero;
        c.which_item = uwb_v1_DownlinkMessage_config_push_tag;
        const bool tag = b.role == sim::BoardRole::kTag;
        BoardConfig config = sim::ScenarioConfig(site_->world(), true, tag ? tag_slot_++ : 0);
        config.revision = 3;
        ConfigToPart(config, 0, &c.item.config_push);
        Send(p, {w, c});
        for (size_t part = 1; part < ConfigPartCount(config); ++part) {  // tables of more than 24
          ConfigToPart(config, part, &c.item.config_push);
          Send(p, {c});
        }
        break;
      }
      case uwb_v1_UplinkMessage_config_ack_tag:
        EXPECT_EQ(m.item.config_ack.revision, 3u);
        acks_applied += m.item.config_ack.result == uwb_v1_ConfigResult_CONFIG_RESULT_APPLIED;
        break;
      case uwb_v1_UplinkMessage_range_report_tag: ++range_reports; break;
      case uwb_v1_UplinkMessage_position_report_tag: ++position_reports; break;
      case uwb_v1_UplinkMessage_heartbeat_tag: ++heartbeats; break;
      default: break;
    }
    if (on_item) on_item(p.board, m);
  }

 public:
  // Every uplink item after the built-in handling above (e.g. the OTA messages of a test).
  std::function<void(size_t board, const uwb_v1_UplinkMessage& item)> on_item;
  // Sends `items` in one sealed Downlink to board `board` (in session).
  void SendTo(size_t board, const std::vector<uwb_v1_DownlinkMessage>& items) {
    auto it = peers_.find(board);
    if (it == peers_.end() || !it->second.sealer) return;
    Send(it->second, items);
  }

 private:
  void Send(GatewayPeer& p, const std::vector<uwb_v1_DownlinkMessage>& items) {
    auto d = std::make_unique<uwb_v1_Downlink>();
    *d = uwb_v1_Downlink_init_zero;
    for (const auto& it : items) d->items[d->items_count++] = it;
    std::vector<uint8_t> payload(kMaxDatagramBytes), frame(kMaxDatagramBytes);
    pb_ostream_t os = pb_ostream_from_buffer(payload.data(), payload.size());
    ASSERT_TRUE(pb_encode(&os, uwb_v1_Downlink_fields, d.get()));
    const Result<size_t> n =
        p.sealer->Seal(std::span<const uint8_t>(payload.data(), os.bytes_written), frame);
    ASSERT_TRUE(n.ok());
    site_->platform(p.board).udp.Deliver(std::span<const uint8_t>(frame.data(), n.value()));
  }

  sim::SimSite* site_;
  KeyPair keys_;
  std::map<size_t, GatewayPeer> peers_;
  uint32_t tag_slot_ = 0;
};

}  // namespace uwb::testing
