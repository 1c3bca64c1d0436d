#include "daemon/core/device_registry.h"

#include <spdlog/spdlog.h>

#include <cstring>

#include "core/protocol/handshake.h"
#include "daemon/devices/short_address.h"
#include "daemon/metrics/metrics_registry.h"

namespace uwb {
namespace {

// Board ids in messages as on every public surface: 0x + 16 hex digits.
Status NoSuchDevice(uint64_t id) { return Status(StatusCode::kNotFound, fmt::format("no device {:#018x}", id)); }


}  // namespace

DeviceRegistry::DeviceRegistry(RegistryOptions options, const KeyPair& gateway_key, DatagramTransport& transport,
                               StoreExecutor& store, HistoryBatcher& history, DropCounters& drops,
                               SourceRateLimiter& answer_limiter, const Clock& clock, MetricsRegistry& m,
                               RegistryListener& listener)
    : options_(options),
      key_(gateway_key),
      transport_(transport),
      store_(store),
      history_(history),
      drops_(drops),
      answer_limiter_(answer_limiter),
      clock_(clock),
      listener_(listener) {
  commands_sent_ = &m.AddCounter("uwbd_commands_sent_total", "Command downlinks sent to boards (identify, reboot).");
  challenges_sent_ = &m.AddCounter("uwbd_handshake_challenges_total", "Challenges sent in answer to a Hello.");
  hello_requests_sent_ = &m.AddCounter("uwbd_handshake_hello_requests_total",
                                       "Empty Challenges sent for sealed frames no session opens (say Hello).");
  sessions_established_ = &m.AddCounter("uwbd_sessions_established_total",
                                        "Sessions established by a proven handshake (new or replacing one).");
  answers_suppressed_ = &m.AddCounter("uwbd_unauthenticated_answers_suppressed_total",
                                      "Answers to unauthenticated frames not sent: larger than the frame.");
  auto_approvals_ = &m.AddCounter("uwbd_auto_approvals_total", "Boards approved by enroll=auto.");
  auto_approvals_capped_ = &m.AddCounter("uwbd_auto_approvals_capped_total",
                                         "Boards left pending by enroll=auto's per-minute or total cap.");
  auto& cmd_acks = m.AddCounterFamily("uwbd_command_acks_total", "CommandAcks received, by result.", {"result"});
  static_assert(v1::COMMAND_RESULT_UNSPECIFIED == 0 && v1::COMMAND_RESULT_DONE == 1 &&
                    v1::COMMAND_RESULT_REJECTED == 2 && v1::COMMAND_RESULT_UNSUPPORTED == 3,
                "command_acks_ is indexed by CommandResult");
  command_acks_ = {&cmd_acks.WithLabels({"unspecified"}), &cmd_acks.WithLabels({"done"}),
                   &cmd_acks.WithLabels({"rejected"}), &cmd_acks.WithLabels({"unsupported"})};
  auto& by_state = m.AddGaugeFamily("uwbd_devices", "Devices by enrollment state.", {"state"});
  static_assert(size_t(DeviceState::kPending) == 0 && size_t(DeviceState::kApproved) == 1 &&
                    size_t(DeviceState::kRejected) == 2,
                "devices_by_state_ is indexed by DeviceState");
  devices_by_state_[0] = &by_state.WithLabels({"pending"});
  devices_by_state_[1] = &by_state.WithLabels({"approved"});
  devices_by_state_[2] = &by_state.WithLabels({"rejected"});
}

DeviceRegistry::~DeviceRegistry() { WipeKey(&key_.secret_key); }

void DeviceRegistry::Load(std::vector<DeviceRecord> records) {
  for (DeviceRecord& r : records) {
    GatewayDevice& dev = Add(r.device_id);
    if (r.state == DeviceState::kPending) ++pending_count_;
    dev.record = std::move(r);
  }
}

GatewayDevice& DeviceRegistry::Add(uint64_t id) { return devices_.try_emplace(id).first->second; }

GatewayDevice* DeviceRegistry::Find(uint64_t id) {
  auto it = devices_.find(id);
  return it == devices_.end() ? nullptr : &it->second;
}
const GatewayDevice* DeviceRegistry::Find(uint64_t id) const {
  auto it = devices_.find(id);
  return it == devices_.end() ? nullptr : &it->second;
}

uint32_t DeviceRegistry::approved_tags() const {
  uint32_t n = 0;
  for (const auto& [id, d] : devices_) {
    if (d.record.state == DeviceState::kApproved && d.record.role == DeviceRole::kTag) ++n;
  }
  return n;
}

uint32_t DeviceRegistry::SlotOf(const GatewayDevice& dev) const {
  if (dev.record.role != DeviceRole::kTag) return 0;
  // Slots in device-id order of the approved tags: stable, distinct, dense.
  uint32_t slot = 0;
  for (const auto& [id, d] : devices_) {
    if (d.record.state == DeviceState::kApproved && d.record.role == DeviceRole::kTag && id < dev.record.device_id) {
      ++slot;
    }
  }
  return slot;
}

// ---- handshakes ----

void DeviceRegistry::SendChallenge(uint64_t device_id, const HandshakeNonces* nonces, const ReceivedDatagram& cause) {
  downlink_.Clear();
  v1::Challenge* c = downlink_.add_items()->mutable_challenge();
  if (nonces != nullptr) {
    c->set_board_nonce(std::string(reinterpret_cast<const char*>(nonces->board.data()), nonces->board.size()));
    c->set_gateway_nonce(std::string(reinterpret_cast<const char*>(nonces->gateway.data()), nonces->gateway.size()));
  }
  const size_t n = downlink_.ByteSizeLong();
  if (n > kMaxSealedPayloadBytes || !downlink_.SerializeToArray(tx_payload_.data(), static_cast<int>(n))) return;
  const Result<size_t> frame =
      EncodeChallengeFrame(device_id, std::span<const uint8_t>(tx_payload_.data(), n), tx_frame_);
  if (!frame.ok()) return;
  // An answer to an unauthenticated frame is never larger than that frame: no amplification.
  if (!AnswerAllowed(frame.value(), cause.bytes.size())) {
    answers_suppressed_->Increment();
    return;
  }
  if (!transport_.Send(std::span<const uint8_t>(tx_frame_.data(), frame.value()), cause.from)) return;
  (nonces != nullptr ? challenges_sent_ : hello_requests_sent_)->Increment();
}

void DeviceRegistry::OnHello(const FrameHeader& h, const v1::Hello& hello, const ReceivedDatagram& d, const Now& now) {
  if (hello.device_id() != h.device_id || hello.public_key().size() != kPublicKeyBytes ||
      hello.board_nonce().size() != kHandshakeNonceBytes) {
    return drops_.Count(DropReason::kBadHello);
  }
  // An unsealed Hello is only a claim: it never changes a device, its session or its endpoint. It
  // gets a Challenge (to its source, no larger than it); the sealed proof does the rest.
  PublicKey pk;
  std::memcpy(pk.data(), hello.public_key().data(), pk.size());
  const GatewayDevice* dev = Find(h.device_id);
  if (dev != nullptr && dev->record.state != DeviceState::kPending) {
    if (dev->record.public_key != pk) {
      spdlog::warn("device {:#018x}: Hello with a different key (fingerprint {}); ignored, re-enrolment needs "
                   "an operator",
                   h.device_id, FingerprintOf(pk).data());
      return drops_.Count(DropReason::kKeyMismatch);
    }
    if (dev->record.state == DeviceState::kRejected) return drops_.Count(DropReason::kRejectedDevice);
  }
  if (dev == nullptr && pending_count_ + hello_in_flight_.size() >= options_.max_pending_devices) {
    return drops_.Count(DropReason::kPendingLimit);
  }
  HandshakeNonces nonces;
  std::memcpy(nonces.board.data(), hello.board_nonce().data(), kHandshakeNonceBytes);
  SessionKeys keys;
  if (!RandomNonce(&nonces.gateway).ok() || !GatewayHandshakeKeys(key_, pk, nonces, &keys).ok()) {
    return drops_.Count(DropReason::kBadHello);
  }
  handshakes_.Add(pk, h.device_id, nonces, keys, now.mono_ns);
  WipeKey(&keys.rx);
  WipeKey(&keys.tx);
  SendChallenge(h.device_id, &nonces, d);
}

void DeviceRegistry::OnUnsessioned(GatewayDevice* dev, const FrameHeader& h, const ReceivedDatagram& d,
                                   RejectReason why, const Now& now) {
  size_t payload_size = 0;
  if (std::optional<PendingHandshake> hs = handshakes_.Prove(h, d.bytes, payload_, &payload_size, now.mono_ns)) {
    return OnProof(*hs, h, payload_size, d.from, now);
  }
  if (dev == nullptr) {
    return drops_.Count(why == RejectReason::kNoSession ? DropReason::kUnknownDevice : DropReasonOf(why));
  }
  if (dev->record.state == DeviceState::kRejected) return drops_.Count(DropReason::kRejectedDevice);
  drops_.Count(DropReasonOf(why));
  // A known board whose frames no session opens (uwbd restarted, or its session was replaced): ask
  // it for a Hello. Unauthenticated, so rate-limited per source and never larger than the frame.
  if (why == RejectReason::kNoSession && answer_limiter_.Allow(d.from.key(), now.mono_ns)) {
    SendChallenge(h.device_id, nullptr, d);
  }
}

void DeviceRegistry::OnProof(const PendingHandshake& hs, const FrameHeader& h, size_t payload_size,
                             const PeerAddress& from, const Now& now) {
  // The frame opened under keys only the holder of the board's secret key can derive, for the
  // gateway's fresh nonce: the board is who its Hello claimed, and this is not a replay. Its
  // content must be that Hello again (now authenticated).
  if (!proof_.ParseFromArray(payload_.data(), static_cast<int>(payload_size))) {
    return drops_.Count(DropReason::kDecodeError);
  }
  const v1::Hello* hello = nullptr;
  for (const v1::UplinkMessage& m : proof_.items()) {
    if (m.item_case() == v1::UplinkMessage::kHello) hello = &m.hello();
  }
  if (hello == nullptr || hello->device_id() != h.device_id || hello->public_key().size() != kPublicKeyBytes ||
      std::memcmp(hello->public_key().data(), hs.board_public.data(), kPublicKeyBytes) != 0) {
    return drops_.Count(DropReason::kBadProof);
  }
  std::optional<DeviceRole> role;
  if (hello->role() == v1::ROLE_TAG) role = DeviceRole::kTag;
  if (hello->role() == v1::ROLE_ANCHOR) role = DeviceRole::kAnchor;
  GatewayDevice* known = Find(h.device_id);
  if (known != nullptr && known->record.state != DeviceState::kPending) {
    GatewayDevice& dev = *known;
    // The key was checked at the Hello; an operator may have changed the device since.
    if (dev.record.public_key != hs.board_public) return drops_.Count(DropReason::kKeyMismatch);
    if (dev.record.state == DeviceState::kRejected) return drops_.Count(DropReason::kRejectedDevice);
    EstablishSession(dev, hs, h.counter, from);
    dev.hello_role = role;
    if (hello->firmware_version() != dev.record.firmware_version) {
      dev.record.firmware_version = hello->firmware_version();
      history_.Touch(DeviceTouch{h.device_id, now.wall_ms(), hello->firmware_version()});
    }
    SendWelcome(dev, v1::ENROLLMENT_RESULT_ACCEPTED);
    listener_.OnApprovedSession(dev, now);
    return;
  }
  DeviceHello dh;
  dh.device_id = h.device_id;
  dh.public_key = hs.board_public;
  dh.firmware_version = hello->firmware_version();
  dh.hardware_revision = std::to_string(hello->hardware_revision());
  dh.role = role;
  dh.seen_at_ms = now.wall_ms();
  if (known != nullptr && known->record.public_key == dh.public_key &&
      known->record.firmware_version == dh.firmware_version) {
    EstablishSession(*known, hs, h.counter, from);
    known->hello_role = role;
    AfterPendingHello(*known, now);
    return;
  }
  if (known == nullptr && pending_count_ + hello_in_flight_.size() >= options_.max_pending_devices) {
    return drops_.Count(DropReason::kPendingLimit);
  }
  // New board, or a pending one with another key or firmware: store it (durable), then carry on in
  // PendingHelloStored. Proofs of the board meanwhile are ignored.
  if (!hello_in_flight_.insert(h.device_id).second) return;
  StoreThen(store_, [dh](Store& s) { return s.UpsertDevicePending(dh); },
            [this, dh, hs, counter = h.counter, from](Result<DeviceUpsert> up) {
              PendingHelloStored(dh, hs, counter, from, std::move(up));
            });
}

void DeviceRegistry::PendingHelloStored(const DeviceHello& dh, const PendingHandshake& hs, uint64_t proof_counter,
                                        const PeerAddress& from, Result<DeviceUpsert> up) {
  PendingHandshake keys = hs;  // wiped below
  hello_in_flight_.erase(dh.device_id);
  if (!up.ok()) {
    spdlog::warn("device {:#018x}: {}", dh.device_id, up.status().ToString());
    WipeKey(&keys.keys.rx);
    WipeKey(&keys.keys.tx);
    return drops_.Count(up.status().code() == StatusCode::kFailedPrecondition ? DropReason::kKeyMismatch
                                                                              : DropReason::kStoreError);
  }
  const bool is_new = Find(dh.device_id) == nullptr;
  GatewayDevice& dev = Add(dh.device_id);
  if (is_new && up->device.state == DeviceState::kPending) ++pending_count_;
  dev.record = up->device;
  if (up->created) {
    spdlog::info("device {:#018x} ({}, firmware {}) pending approval, key fingerprint {}", dh.device_id,
                 dh.role ? DeviceRoleName(*dh.role) : "no role", dh.firmware_version,
                 FingerprintOf(dh.public_key).data());
  }
  dev.hello_role = dh.role;
  if (dev.record.state == DeviceState::kPending && dev.record.public_key == keys.board_public) {
    EstablishSession(dev, keys, proof_counter, from);
    AfterPendingHello(dev, clock_.now());
  }
  WipeKey(&keys.keys.rx);
  WipeKey(&keys.keys.tx);
}

void DeviceRegistry::EstablishSession(GatewayDevice& dev, const PendingHandshake& hs, uint64_t proof_counter,
                                      const PeerAddress& from) {
  dev.opener.SetSession(dev.record.device_id, hs.keys.rx);  // fresh replay window
  dev.opener.replay_window().Accept(proof_counter);
  dev.sealer.emplace(Direction::kDownlink, dev.record.device_id, hs.keys.tx, 1);
  dev.endpoint = from;  // the proof authenticated
  dev.session = true;
  sessions_established_->Increment();
}

bool DeviceRegistry::Accept(GatewayDevice& dev, const ReceivedDatagram& d, const v1::Uplink& up, const Now& now) {
  // Authenticated and fresh under the device's session: the only thing that moves its endpoint.
  if (!(dev.endpoint == d.from)) dev.endpoint = d.from;
  if (dev.record.state != DeviceState::kApproved) {  // a pending board's session carries no data
    for (const v1::UplinkMessage& m : up.items()) {
      if (m.item_case() != v1::UplinkMessage::kHello) {
        drops_.Count(DropReason::kNotApproved);
        return false;
      }
    }
    return false;
  }
  if (now.mono_ns - dev.last_touch_ns > 1'000'000'000) {
    dev.last_touch_ns = now.mono_ns;
    history_.Touch(DeviceTouch{dev.record.device_id, d.rx_realtime_ns / 1'000'000, std::nullopt});
    dev.record.last_seen_ms = d.rx_realtime_ns / 1'000'000;
  }
  return true;
}

// ---- enrollment ----

bool DeviceRegistry::AutoApproveAllowed(uint64_t id, int64_t now_ns) {
  while (!auto_approvals_ns_.empty() && now_ns - auto_approvals_ns_.front() >= 60'000'000'000) {
    auto_approvals_ns_.pop_front();
  }
  const bool minute_full = auto_approvals_ns_.size() >= options_.auto_approve_per_minute;
  const bool total_full = auto_approvals_total_ >= options_.auto_approve_max_total;
  if (!minute_full && !total_full) {
    auto_approvals_ns_.push_back(now_ns);
    ++auto_approvals_total_;
    return true;
  }
  auto_approvals_capped_->Increment();
  if (now_ns - auto_cap_logged_ns_ >= 10'000'000'000) {
    auto_cap_logged_ns_ = now_ns;
    spdlog::warn("enroll=auto: device {:#018x} left pending: {} (auto_approve_per_minute {}, "
                 "auto_approve_max_total {}); approve it by hand",
                 id, total_full ? "the total cap is reached" : "the per-minute cap is reached",
                 options_.auto_approve_per_minute, options_.auto_approve_max_total);
  }
  return false;
}

void DeviceRegistry::AfterPendingHello(GatewayDevice& dev, const Now& now) {
  const uint64_t id = dev.record.device_id;
  if (options_.enroll == EnrollMode::kAuto && AutoApproveAllowed(id, now.mono_ns)) {
    listener_.AutoApprove(id);
    return;
  }
  // Tell the board it waits for an operator (sealed in its session; its uplinks stay ignored until
  // approval), so that it keeps asking at its slower pending pace.
  SendWelcome(dev, v1::ENROLLMENT_RESULT_PENDING);
}

void DeviceRegistry::AutoApproveDone(uint64_t id, const Result<ControlReply>& r) {
  if (r.ok()) {
    auto_approvals_->Increment();
    spdlog::warn("enroll=auto: device {:#018x} approved without an operator", id);
    return;
  }
  spdlog::warn("auto-approve of {:#018x} failed: {}", id, r.status().message());
  GatewayDevice* d = Find(id);
  if (d != nullptr && d->record.state == DeviceState::kPending) SendWelcome(*d, v1::ENROLLMENT_RESULT_PENDING);
}

void DeviceRegistry::Approve(uint64_t id, std::optional<DeviceRole> role,
                             std::function<void(Result<ControlReply>, bool)> done) {
  GatewayDevice* found = Find(id);
  if (found == nullptr) return done(NoSuchDevice(id), false);
  GatewayDevice& dev = *found;
  const DeviceRole want = role ? *role : dev.hello_role ? *dev.hello_role : dev.record.role.value_or(DeviceRole::kTag);
  if (dev.record.state == DeviceState::kApproved && dev.record.role == want) return done(ControlReply{}, false);
  uint16_t address = 0;
  if (dev.record.short_address) {
    address = *dev.record.short_address;
  } else {
    std::vector<uint16_t> used;
    used.reserve(devices_.size());
    for (const auto& [other, d] : devices_) {
      if (d.record.short_address) used.push_back(*d.record.short_address);
    }
    const auto free = LowestFreeShortAddress(used);
    if (!free) return done(Status(StatusCode::kResourceExhausted, "no free UWB short address"), false);
    address = *free;
  }
  StoreThen(store_, [id, address, want](Store& s) { return s.ApproveDevice(id, address, want); },
            [this, id, want, address, done = std::move(done)](Result<DeviceRecord> r) {
              if (!r.ok()) return done(r.status(), false);
              GatewayDevice& dev = devices_.at(id);
              if (dev.record.state == DeviceState::kPending && pending_count_ > 0) --pending_count_;
              dev.record = *r;
              spdlog::info("device {:#018x} approved as {} with short address {:#06x}", id, DeviceRoleName(want),
                           address);
              // With a session the board hears it now; without one (uwbd restarted since its Hello)
              // it is welcomed at its next handshake.
              if (dev.session) SendWelcome(dev, v1::ENROLLMENT_RESULT_ACCEPTED);
              done(ControlReply{}, true);
            });
}

void DeviceRegistry::Reject(uint64_t id, Done done) {
  if (Find(id) == nullptr) return done(NoSuchDevice(id));
  StoreThen(store_, [id](Store& s) { return s.RejectDevice(id); },
            [this, id, done = std::move(done)](Result<DeviceRecord> r) {
              if (!r.ok()) return done(r.status());
              GatewayDevice& dev = devices_.at(id);
              if (dev.record.state == DeviceState::kPending && pending_count_ > 0) --pending_count_;
              dev.record = *r;
              if (dev.session) SendWelcome(dev, v1::ENROLLMENT_RESULT_REJECTED);
              dev.opener.ClearSession();
              dev.sealer.reset();
              dev.session = false;
              spdlog::info("device {:#018x} rejected", id);
              done(ControlReply{});
            });
}

void DeviceRegistry::UpdateRecord(const DeviceRecord& r) {
  if (GatewayDevice* d = Find(r.device_id)) d->record = r;
}

namespace {

v1::CommandType CommandTypeOf(BoardCommand c) {
  switch (c) {
    case BoardCommand::kIdentify: return v1::COMMAND_TYPE_IDENTIFY;
    case BoardCommand::kReboot: return v1::COMMAND_TYPE_REBOOT;
    case BoardCommand::kOtaApply: return v1::COMMAND_TYPE_OTA_APPLY;
    case BoardCommand::kOtaAbort: return v1::COMMAND_TYPE_OTA_ABORT;
  }
  return v1::COMMAND_TYPE_UNSPECIFIED;
}

const char* CommandNameOf(BoardCommand c) {
  switch (c) {
    case BoardCommand::kIdentify: return "identify";
    case BoardCommand::kReboot: return "reboot";
    case BoardCommand::kOtaApply: return "ota_apply";
    case BoardCommand::kOtaAbort: return "ota_abort";
  }
  return "?";
}

}  // namespace

Result<ControlReply> DeviceRegistry::Command(uint64_t id, BoardCommand command, uint32_t duration_ms) {
  GatewayDevice* found = Find(id);
  if (found == nullptr) return NoSuchDevice(id);
  GatewayDevice& dev = *found;
  if (dev.record.state != DeviceState::kApproved) {
    return Status(StatusCode::kFailedPrecondition, "device is not approved");
  }
  if (!dev.session || !dev.endpoint.valid()) {
    return Status(StatusCode::kFailedPrecondition, "no session with the device yet: not heard from since approval");
  }
  if (++last_command_id_ == 0) last_command_id_ = 1;
  downlink_.Clear();
  v1::Command* c = downlink_.add_items()->mutable_command();
  c->set_command_id(last_command_id_);
  c->set_type(CommandTypeOf(command));
  c->set_duration_ms(duration_ms);
  if (!SendDownlink(dev, downlink_)) return Status(StatusCode::kUnavailable, "sending the command failed");
  commands_sent_->Increment();
  spdlog::info("device {:#018x}: command {} {} ({} ms) sent", id, last_command_id_,
               CommandNameOf(command), duration_ms);
  ControlReply r;
  r.command_id = last_command_id_;
  return r;
}

void DeviceRegistry::OnCommandAck(const GatewayDevice& dev, const v1::CommandAck& ack) {
  const size_t i = size_t(ack.result()) < command_acks_.size() ? size_t(ack.result()) : 0;
  command_acks_[i]->Increment();
  spdlog::info("device {:#018x}: command {} acked: {}", dev.record.device_id, ack.command_id(),
               v1::CommandResult_Name(ack.result()));
}

bool DeviceRegistry::SendDownlink(GatewayDevice& dev, const v1::Downlink& msg) {
  if (!dev.sealer || !dev.endpoint.valid()) return false;
  const size_t n = msg.ByteSizeLong();
  if (n > kMaxSealedPayloadBytes || !msg.SerializeToArray(tx_payload_.data(), static_cast<int>(n))) return false;
  const Result<size_t> sealed = dev.sealer->Seal(std::span<const uint8_t>(tx_payload_.data(), n), tx_frame_);
  if (!sealed.ok()) return false;
  return transport_.Send(std::span<const uint8_t>(tx_frame_.data(), sealed.value()), dev.endpoint);
}

void DeviceRegistry::SendWelcome(GatewayDevice& dev, v1::EnrollmentResult result) {
  downlink_.Clear();
  v1::Welcome* w = downlink_.add_items()->mutable_welcome();
  w->set_result(result);
  if (result == v1::ENROLLMENT_RESULT_ACCEPTED) {
    w->set_short_address(dev.record.short_address.value_or(0));
    w->set_role(dev.record.role == DeviceRole::kAnchor ? v1::ROLE_ANCHOR : v1::ROLE_TAG);
  }
  SendDownlink(dev, downlink_);
}

void DeviceRegistry::Tick(const Now& now) { handshakes_.Expire(now.mono_ns); }

void DeviceRegistry::RefreshMetrics() {
  std::array<int, 3> states{};
  for (const auto& [id, d] : devices_) ++states[size_t(d.record.state)];
  for (size_t i = 0; i < 3; ++i) devices_by_state_[i]->Set(states[i]);
}

}  // namespace uwb
