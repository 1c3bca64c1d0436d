#include "firmware/app/gateway_session.h"

#include <cstring>

#include <pb_decode.h>
#include <pb_encode.h>

#include "core/protocol/frame_header.h"
#include "core/protocol/protocol_init.h"
#include "firmware/app/board_settings.h"
#include "firmware/app/npb_enum.h"
#include "firmware/app/tag_schedule.h"

namespace uwb {
namespace {

// Largest protobuf payload in one sealed datagram the platform accepts.
constexpr size_t kMaxUplinkPayload = hal::kMaxDatagramBytes - kSealOverheadBytes;

void CopyString(char* dst, size_t cap, const char* src) {
  size_t i = 0;
  for (; src != nullptr && src[i] != '\0' && i + 1 < cap; ++i) dst[i] = src[i];
  dst[i] = '\0';
}

}  // namespace

Status GatewaySession::Start(const SessionSettings& settings, SessionHandler* handler,
                             int64_t now_ns) {
  settings_ = settings;
  CopyString(firmware_version_.data(), firmware_version_.size(),
             settings.firmware_version != nullptr ? settings.firmware_version : kFirmwareVersion);
  handler_ = handler;
  started_ = false;
  Status s = LoadIdentity();
  if (!s.ok()) return s;
  std::array<uint8_t, kDeviceIdentityBytes> rec{};
  ++identity_.counter_epoch;
  const Result<size_t> len = EncodeDeviceIdentity(identity_, rec);
  s = identity_store_.Save(std::span<const uint8_t>(rec.data(), len.value()));
  if (!s.ok()) return s;

  // No session until a handshake completes (keys are new for every session).
  next_counter_ = (uint64_t{identity_.counter_epoch} << 32) | 1;
  opener_.ClearSession();
  sealer_ = FrameSealer(Direction::kUplink, settings_.device_id, SessionKey{}, next_counter_);
  hello_sealer_ = FrameSealer(Direction::kUplink, settings_.device_id, SessionKey{}, next_counter_);
  session_ = false;
  hello_sent_ = false;
  for (Candidate& c : candidates_) c.active = false;
  uplink_ = uwb_v1_Uplink_init_zero;
  hello_interval_ns_ = settings_.hello_interval_ns;
  next_hello_ns_ = now_ns;
  last_hello_ns_ = now_ns - settings_.hello_interval_ns;
  next_heartbeat_ns_ = now_ns + settings_.heartbeat_interval_ns;
  started_ = true;
  return Status::Ok();
}

Status GatewaySession::LoadIdentity() {
  has_identity_ = false;
  Status s = ProtocolInit();
  if (!s.ok()) return s;
  std::array<uint8_t, kDeviceIdentityBytes> rec{};
  const Result<size_t> n = identity_store_.Load(rec);
  if (!n.ok() || !DecodeDeviceIdentity(std::span<const uint8_t>(rec.data(), n.value()), &identity_).ok()) {
    identity_ = DeviceIdentity{};
    s = GenerateKeyPair(&identity_.keys);
    if (!s.ok()) return s;
    const Result<size_t> len = EncodeDeviceIdentity(identity_, rec);
    s = identity_store_.Save(std::span<const uint8_t>(rec.data(), len.value()));
    if (!s.ok()) return s;
  }
  has_identity_ = true;
  return Status::Ok();
}

Status GatewaySession::EraseIdentity() {
  identity_ = DeviceIdentity{};
  started_ = false;
  has_identity_ = false;
  // A record that does not decode forces a new key pair at the next Start(); written twice so that
  // neither slot keeps the old keys.
  const std::array<uint8_t, 1> bad{0xFF};
  Status s = identity_store_.Save(bad);
  if (!s.ok()) return s;
  return identity_store_.Save(bad);
}

int64_t GatewaySession::Service(int64_t now_ns) {
  if (!started_) return now_ns + settings_.heartbeat_interval_ns;
  for (int i = 0; i < 16; ++i) {  // bounded work per call
    const Result<size_t> r = udp_->Receive(rx_buf_.data(), rx_buf_.size());
    if (!r.ok()) {
      ++counters_.downlink_rejected;
      continue;
    }
    if (r.value() == 0) break;
    HandleDatagram(r.value(), now_ns);
  }
  if ((!welcomed() || rehello_) && now_ns >= next_hello_ns_) {
    SendHello(now_ns);
    next_hello_ns_ = now_ns + hello_interval_ns_;
  }
  if (welcomed() && now_ns >= next_heartbeat_ns_) {
    SendHeartbeat();
    next_heartbeat_ns_ = now_ns + settings_.heartbeat_interval_ns;
  }
  if (!welcomed()) return next_hello_ns_;
  return rehello_ && next_hello_ns_ < next_heartbeat_ns_ ? next_hello_ns_ : next_heartbeat_ns_;
}

void GatewaySession::HandleDatagram(size_t len, int64_t now_ns) {
  FrameHeader header;
  if (ParseFrameHeader(std::span<const uint8_t>(rx_buf_.data(), len), &header) == HeaderError::kNone &&
      !header.sealed()) {
    // A Challenge (or garbage with the hello flag): unauthenticated, opened without a session.
    FrameOpener unsealed(Direction::kDownlink, kMaxDatagramBytes);
    const OpenedFrame f = unsealed.Open(std::span<const uint8_t>(rx_buf_.data(), len), payload_buf_);
    if (f.kind != OpenedFrame::Kind::kChallenge || f.header.device_id != settings_.device_id) {
      ++counters_.downlink_rejected;
      return;
    }
    HandleChallenge(f.payload_size, now_ns);
    return;
  }
  const OpenedFrame f = OpenSealed(len);
  if (f.kind != OpenedFrame::Kind::kSealed) {
    ++counters_.downlink_rejected;
    return;
  }
  HandleDownlink(f.payload_size);
}

OpenedFrame GatewaySession::OpenSealed(size_t len) {
  const std::span<const uint8_t> datagram(rx_buf_.data(), len);
  for (Candidate& c : candidates_) {
    if (!c.active) continue;
    const OpenedFrame f = c.opener.Open(datagram, payload_buf_);
    if (!f.ok()) continue;
    // The gateway proved the candidate: it becomes the session, the other candidates are dropped.
    opener_ = c.opener;
    sealer_ = c.sealer;
    session_ = true;
    ++counters_.sessions;
    for (Candidate& other : candidates_) other.active = false;
    return f;
  }
  return opener_.Open(datagram, payload_buf_);
}

void GatewaySession::HandleChallenge(size_t payload_size, int64_t now_ns) {
  downlink_ = uwb_v1_Downlink_init_zero;
  pb_istream_t is = pb_istream_from_buffer(payload_buf_.data(), payload_size);
  if (!pb_decode(&is, uwb_v1_Downlink_fields, &downlink_) || downlink_.items_count != 1 ||
      downlink_.items[0].which_item != uwb_v1_DownlinkMessage_challenge_tag) {
    ++counters_.downlink_rejected;
    return;
  }
  const uwb_v1_Challenge& ch = downlink_.items[0].item.challenge;
  if (ch.board_nonce.size == 0 && ch.gateway_nonce.size == 0) {
    // The gateway has no session for us: say Hello soon, at most once per hello interval (a forged
    // request costs one Hello; the current session stays until a new one is proven).
    ++counters_.hello_requests;
    const int64_t earliest = last_hello_ns_ + settings_.hello_interval_ns;
    const int64_t due = earliest > now_ns ? earliest : now_ns;
    if (welcomed() || due < next_hello_ns_) next_hello_ns_ = due;
    rehello_ = true;
    return;
  }
  if (!hello_sent_ || ch.board_nonce.size != kHandshakeNonceBytes ||
      ch.gateway_nonce.size != kHandshakeNonceBytes) {
    ++counters_.downlink_rejected;
    return;
  }
  HandshakeNonces nonces;
  std::memcpy(nonces.board.data(), ch.board_nonce.bytes, kHandshakeNonceBytes);
  std::memcpy(nonces.gateway.data(), ch.gateway_nonce.bytes, kHandshakeNonceBytes);
  if (!NoncesEqual(nonces.board, hello_nonce_)) {
    ++counters_.downlink_rejected;  // answers another (older or forged) Hello
    return;
  }
  for (const Candidate& c : candidates_) {
    if (c.active && NoncesEqual(c.gateway_nonce, nonces.gateway)) return;  // a repeated Challenge
  }
  SessionKeys keys;
  if (!BoardHandshakeKeys(identity_.keys, settings_.gateway_public_key, nonces, &keys).ok()) {
    ++counters_.downlink_rejected;
    return;
  }
  Candidate& c = candidates_[next_candidate_];
  next_candidate_ = (next_candidate_ + 1) % kCandidates;
  c.active = true;
  c.gateway_nonce = nonces.gateway;
  c.opener = FrameOpener(Direction::kDownlink, kMaxDatagramBytes);
  c.opener.SetSession(settings_.device_id, keys.rx);
  c.sealer = FrameSealer(Direction::kUplink, settings_.device_id, keys.tx, next_counter_);
  WipeKey(&keys.rx);
  WipeKey(&keys.tx);
  ++counters_.challenges;
  SendProof(&c);
}

void GatewaySession::HandleDownlink(size_t payload_size) {
  downlink_ = uwb_v1_Downlink_init_zero;
  pb_istream_t is = pb_istream_from_buffer(payload_buf_.data(), payload_size);
  if (!pb_decode(&is, uwb_v1_Downlink_fields, &downlink_)) {
    ++counters_.downlink_rejected;
    return;
  }
  ++counters_.downlink_accepted;
  for (size_t i = 0; i < downlink_.items_count; ++i) {
    const uwb_v1_DownlinkMessage& m = downlink_.items[i];
    uwb_v1_UplinkMessage ack = uwb_v1_UplinkMessage_init_zero;
    switch (m.which_item) {
      case uwb_v1_DownlinkMessage_welcome_tag: {
        const uwb_v1_Welcome& w = m.item.welcome;
        if (NpbEnumValue(w.result) == uwb_v1_EnrollmentResult_ENROLLMENT_RESULT_ACCEPTED && w.short_address != 0 &&
            w.short_address < 0xFFFF) {
          const bool changed = !identity_.welcomed || identity_.short_address != w.short_address;
          identity_.welcomed = true;
          identity_.short_address = static_cast<uint16_t>(w.short_address);
          if (changed) {
            std::array<uint8_t, kDeviceIdentityBytes> rec{};
            const Result<size_t> n = EncodeDeviceIdentity(identity_, rec);
            // Ignored: a failed write keeps the previous record (record_store.h); the board then
            // re-enrolls after a reboot, which the gateway answers with the same address.
            if (n.ok()) identity_store_.Save(std::span<const uint8_t>(rec.data(), *n)).IgnoreError();
          }
          if (handler_ != nullptr) handler_->OnWelcome(identity_.short_address);
        } else {
          // PENDING or REJECTED (authenticated: it opened under the session): not enrolled (any
          // more); keep asking, less often.
          if (identity_.welcomed) {
            identity_.welcomed = false;
            std::array<uint8_t, kDeviceIdentityBytes> rec{};
            const Result<size_t> n = EncodeDeviceIdentity(identity_, rec);
            // Ignored: as above; the stale "welcomed" record only makes the next boot say Hello.
            if (n.ok()) identity_store_.Save(std::span<const uint8_t>(rec.data(), *n)).IgnoreError();
          }
          hello_interval_ns_ = hello_interval_ns_ * 2 > settings_.hello_max_interval_ns
                                   ? settings_.hello_max_interval_ns
                                   : hello_interval_ns_ * 2;
        }
        break;
      }
      case uwb_v1_DownlinkMessage_config_push_tag: {
        ++counters_.config_pushes;
        bool send_ack = true;
        const Status v = handler_ != nullptr ? handler_->OnConfigPush(m.item.config_push, &send_ack)
                                             : Status(StatusCode::kUnavailable, "no handler");
        if (!send_ack) break;
        ack.which_item = uwb_v1_UplinkMessage_config_ack_tag;
        ack.item.config_ack.revision = m.item.config_push.revision;
        ack.item.config_ack.result = ConfigResultOf(v);
        CopyString(ack.item.config_ack.error_detail, sizeof(ack.item.config_ack.error_detail),
                   v.message());
        Ack(ack);
        break;
      }
      case uwb_v1_DownlinkMessage_command_tag: {
        ++counters_.commands;
        ack.which_item = uwb_v1_UplinkMessage_command_ack_tag;
        ack.item.command_ack.command_id = m.item.command.command_id;
        ack.item.command_ack.result =
            handler_ != nullptr ? handler_->OnCommand(m.item.command)
                                : uwb_v1_CommandResult_COMMAND_RESULT_UNSUPPORTED;
        Ack(ack);
        if (NpbEnumValue(m.item.command.type) == uwb_v1_CommandType_COMMAND_TYPE_SEND_HEARTBEAT) SendHeartbeat();
        break;
      }
      case uwb_v1_DownlinkMessage_tag_schedule_tag: {
        ++counters_.tag_schedules;
        const Status v = handler_ != nullptr ? handler_->OnTagSchedule(m.item.tag_schedule)
                                             : Status(StatusCode::kUnavailable, "no handler");
        ack.which_item = uwb_v1_UplinkMessage_tag_schedule_ack_tag;
        ack.item.tag_schedule_ack = TagScheduleAckOf(m.item.tag_schedule.sequence, v);
        Ack(ack);
        break;
      }
      case uwb_v1_DownlinkMessage_board_settings_tag: {
        ++counters_.board_settings;
        const Status v = handler_ != nullptr ? handler_->OnBoardSettings(m.item.board_settings)
                                             : Status(StatusCode::kUnavailable, "no handler");
        ack.which_item = uwb_v1_UplinkMessage_board_settings_ack_tag;
        ack.item.board_settings_ack = BoardSettingsAckOf(m.item.board_settings.sequence, v);
        Ack(ack);
        break;
      }
      case uwb_v1_DownlinkMessage_ota_offer_tag:
        ++counters_.ota_messages;
        if (handler_ != nullptr) handler_->OnOtaOffer(m.item.ota_offer);
        break;
      case uwb_v1_DownlinkMessage_ota_chunk_tag:
        ++counters_.ota_messages;
        if (handler_ != nullptr) handler_->OnOtaChunk(m.item.ota_chunk);
        break;
      default:
        break;
    }
  }
}

void GatewaySession::Ack(const uwb_v1_UplinkMessage& item) {
  // Ignored: acks are best effort like every datagram (UDP); the gateway re-pushes a config
  // until it is acked.
  Queue(item).IgnoreError();
  Flush().IgnoreError();
}

bool GatewaySession::EncodeHello(size_t* size) {
  uwb_v1_Uplink hello = uwb_v1_Uplink_init_zero;
  hello.items_count = 1;
  hello.items[0].which_item = uwb_v1_UplinkMessage_hello_tag;
  uwb_v1_Hello& h = hello.items[0].item.hello;
  h.device_id = settings_.device_id;
  h.hardware_revision = settings_.hardware_revision;
  CopyString(h.firmware_version, sizeof(h.firmware_version), firmware_version_.data());
  h.role = settings_.role;
  std::memcpy(h.public_key, identity_.keys.public_key.data(), 32);
  h.capabilities = settings_.capabilities;
  std::memcpy(h.board_nonce, hello_nonce_.data(), kHandshakeNonceBytes);
  pb_ostream_t os = pb_ostream_from_buffer(payload_buf_.data(), payload_buf_.size());
  if (!pb_encode(&os, uwb_v1_Uplink_fields, &hello)) return false;
  *size = os.bytes_written;
  return true;
}

Result<size_t> GatewaySession::SealNext(FrameSealer* sealer, std::span<const uint8_t> payload) {
  sealer->AdvanceTo(next_counter_);
  const Result<size_t> n = sealer->Seal(payload, tx_buf_);
  if (n.ok()) next_counter_ = sealer->next_counter();
  return n;
}

void GatewaySession::SendHello(int64_t now_ns) {
  // A new board nonce for every Hello: a Challenge can only answer the latest one.
  if (!RandomNonce(&hello_nonce_).ok()) return;
  for (Candidate& c : candidates_) c.active = false;
  rehello_ = false;
  size_t size = 0;
  if (!EncodeHello(&size)) return;
  hello_sealer_.AdvanceTo(next_counter_);
  const Result<size_t> n = hello_sealer_.Hello(std::span<const uint8_t>(payload_buf_.data(), size), tx_buf_);
  if (!n.ok()) return;
  next_counter_ = hello_sealer_.next_counter();
  hello_sent_ = true;
  last_hello_ns_ = now_ns;
  ++counters_.hellos;
  if (udp_->Send(tx_buf_.data(), n.value()).ok()) {
    ++counters_.datagrams_sent;
  } else {
    ++counters_.datagrams_dropped;
  }
}

void GatewaySession::SendProof(Candidate* c) {
  size_t size = 0;
  if (!EncodeHello(&size)) return;
  const Result<size_t> n = SealNext(&c->sealer, std::span<const uint8_t>(payload_buf_.data(), size));
  if (!n.ok()) return;
  if (udp_->Send(tx_buf_.data(), n.value()).ok()) {
    ++counters_.datagrams_sent;
  } else {
    ++counters_.datagrams_dropped;
  }
}

void GatewaySession::SendHeartbeat() {
  uwb_v1_UplinkMessage m = uwb_v1_UplinkMessage_init_zero;
  m.which_item = uwb_v1_UplinkMessage_heartbeat_tag;
  if (handler_ != nullptr) handler_->FillHeartbeat(&m.item.heartbeat);
  m.item.heartbeat.frames_rejected = static_cast<uint32_t>(opener_.counters().rejected_total());
  ++counters_.heartbeats;
  Ack(m);
}

size_t GatewaySession::EncodedSize(const uwb_v1_Uplink& u) const {
  size_t size = 0;
  if (!pb_get_encoded_size(&size, uwb_v1_Uplink_fields, &u)) return SIZE_MAX;
  return size;
}

Status GatewaySession::Queue(const uwb_v1_UplinkMessage& item) {
  if (!started_ || !welcomed()) {
    return Status(StatusCode::kFailedPrecondition, "not enrolled");
  }
  if (uplink_.items_count == 4) Flush().IgnoreError();  // a failed send drops the batch (UDP)
  uplink_.items[uplink_.items_count++] = item;
  if (EncodedSize(uplink_) > kMaxUplinkPayload) {
    --uplink_.items_count;
    Flush().IgnoreError();  // as above
    uplink_.items[uplink_.items_count++] = item;
    if (EncodedSize(uplink_) > kMaxUplinkPayload) {
      uplink_.items_count = 0;
      return Status(StatusCode::kOutOfRange, "item larger than a datagram");
    }
  }
  return Status::Ok();
}

Status GatewaySession::Flush() {
  if (uplink_.items_count == 0) return Status::Ok();
  pb_ostream_t os = pb_ostream_from_buffer(payload_buf_.data(), kMaxUplinkPayload);
  const bool encoded = pb_encode(&os, uwb_v1_Uplink_fields, &uplink_);
  uplink_.items_count = 0;
  if (!encoded) return Status(StatusCode::kInternal, "uplink encoding failed");
  const Result<size_t> n = SealNext(&sealer_, std::span<const uint8_t>(payload_buf_.data(), os.bytes_written));
  if (!n.ok()) return n.status();
  const Status s = udp_->Send(tx_buf_.data(), n.value());
  if (s.ok()) {
    ++counters_.datagrams_sent;
  } else {
    ++counters_.datagrams_dropped;
  }
  return s;
}

}  // namespace uwb
