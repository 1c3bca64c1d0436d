// Gateway: enrollment, sessions, survey and config push (see gateway.h).
#include <spdlog/spdlog.h>

#include <algorithm>
#include <boost/asio/post.hpp>
#include <chrono>
#include <type_traits>

#include "core/protocol/handshake.h"
#include "core/geometry/anchor_limits.h"
#include "daemon/configpush/board_acceptance.h"
#include "daemon/devices/short_address.h"
#include "daemon/ingest/gateway.h"
#include "daemon/metrics/metrics_registry.h"

namespace uwb {
namespace {

int64_t NowNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now().time_since_epoch())
      .count();
}


}  // namespace

template <typename F>
std::future<Result<ControlReply>> Gateway::Post(F&& op) {
  auto promise = std::make_shared<std::promise<Result<ControlReply>>>();
  std::future<Result<ControlReply>> future = promise->get_future();
  boost::asio::post(io_, [this, promise, op = std::forward<F>(op)]() mutable {
    EnqueueControl([this, promise, op = std::move(op)](Done done) mutable {
      op([this, promise, done = std::move(done)](Result<ControlReply> r) {
        if (r.ok() && r->revision == 0) r->revision = revision_;
        promise->set_value(std::move(r));
        done(ControlReply{});
      });
    });
  });
  return future;
}

void Gateway::EnqueueControl(std::function<void(Done)> op) {
  control_queue_.push_back(std::move(op));
  if (!control_busy_) RunNextControl();
}

void Gateway::RunNextControl() {
  if (control_queue_.empty()) {
    control_busy_ = false;
    return;
  }
  control_busy_ = true;
  std::function<void(Done)> op = std::move(control_queue_.front());
  control_queue_.pop_front();
  // The next one starts from a fresh handler, never inside this one's completion.
  op([this](Result<ControlReply>) { boost::asio::post(io_, [this] { RunNextControl(); }); });
}

void Gateway::RunOnStore(std::function<void(Store&)> work) { OnStore(std::move(work)); }

std::future<Result<ControlReply>> Gateway::ApproveDevice(uint64_t device_id, std::optional<DeviceRole> role) {
  return Post([this, device_id, role](Done done) { Approve(device_id, role, std::move(done)); });
}
std::future<Result<ControlReply>> Gateway::RejectDevice(uint64_t device_id) {
  return Post([this, device_id](Done done) { Reject(device_id, std::move(done)); });
}
std::future<Result<ControlReply>> Gateway::UpsertAnchor(const AnchorEdit& edit) {
  return Post([this, edit](Done done) { ApplyAnchorEdit(edit, std::move(done)); });
}
std::future<Result<ControlReply>> Gateway::DeleteAnchor(const std::string& anchor_id) {
  return Post([this, anchor_id](Done done) { ApplyAnchorDelete(anchor_id, std::move(done)); });
}
std::future<Result<ControlReply>> Gateway::SetSiteSettings(const std::string& json) {
  return Post([this, json](Done done) { ApplySiteSettings(json, std::move(done)); });
}
std::future<Result<ControlReply>> Gateway::SendCommand(uint64_t device_id, BoardCommand command, uint32_t duration_ms) {
  return Post([this, device_id, command, duration_ms](Done done) { done(Command(device_id, command, duration_ms)); });
}

// ---- sessions and enrollment ----

void Gateway::SendChallenge(uint64_t device_id, const HandshakeNonces* nonces, const ReceivedDatagram& cause) {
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
  if (!udp_.Send(std::span<const uint8_t>(tx_frame_.data(), frame.value()), cause.from)) return;
  (nonces != nullptr ? challenges_sent_ : hello_requests_sent_)->Increment();
}

void Gateway::HandleHello(const FrameHeader& h, const v1::Hello& hello, const ReceivedDatagram& d, int64_t now_ns) {
  if (hello.device_id() != h.device_id || hello.public_key().size() != kPublicKeyBytes ||
      hello.board_nonce().size() != kHandshakeNonceBytes) {
    return Drop(DropReason::kBadHello);
  }
  // An unsealed Hello is only a claim: it never changes a device, its session or its endpoint. It
  // gets a Challenge (to its source, no larger than it); the sealed proof does the rest.
  PublicKey pk;
  std::memcpy(pk.data(), hello.public_key().data(), pk.size());
  auto it = devices_.find(h.device_id);
  if (it != devices_.end() && it->second.record.state != DeviceState::kPending) {
    if (it->second.record.public_key != pk) {
      spdlog::warn("device {:#018x}: Hello with a different key (fingerprint {}); ignored, re-enrolment needs "
                   "an operator",
                   h.device_id, FingerprintOf(pk).data());
      return Drop(DropReason::kKeyMismatch);
    }
    if (it->second.record.state == DeviceState::kRejected) return Drop(DropReason::kRejectedDevice);
  }
  if (it == devices_.end() && pending_count_ + hello_in_flight_.size() >= options_.max_pending_devices) {
    return Drop(DropReason::kPendingLimit);
  }
  HandshakeNonces nonces;
  std::memcpy(nonces.board.data(), hello.board_nonce().data(), kHandshakeNonceBytes);
  SessionKeys keys;
  if (!RandomNonce(&nonces.gateway).ok() || !GatewayHandshakeKeys(key_, pk, nonces, &keys).ok()) {
    return Drop(DropReason::kBadHello);
  }
  handshakes_.Add(pk, h.device_id, nonces, keys, now_ns);
  WipeKey(&keys.rx);
  WipeKey(&keys.tx);
  SendChallenge(h.device_id, &nonces, d);
}

void Gateway::HandleUnsessioned(Device* dev, const FrameHeader& h, const ReceivedDatagram& d, RejectReason why,
                                int64_t now_ns) {
  size_t payload_size = 0;
  if (std::optional<PendingHandshake> hs = handshakes_.Prove(h, d.bytes, payload_, &payload_size, now_ns)) {
    return HandleProof(*hs, h, payload_size, d.from, now_ns);
  }
  if (dev == nullptr) return Drop(why == RejectReason::kNoSession ? DropReason::kUnknownDevice : DropReason(why));
  if (dev->record.state == DeviceState::kRejected) return Drop(DropReason::kRejectedDevice);
  Drop(static_cast<DropReason>(why));
  // A known board whose frames no session opens (uwbd restarted, or its session was replaced): ask
  // it for a Hello. Unauthenticated, so rate-limited per source and never larger than the frame.
  if (why == RejectReason::kNoSession && hello_limiter_.Allow(d.from.key(), now_ns)) SendChallenge(h.device_id, nullptr, d);
}

void Gateway::HandleProof(const PendingHandshake& hs, const FrameHeader& h, size_t payload_size,
                          const PeerAddress& from, int64_t now_ns) {
  // The frame opened under keys only the holder of the board's secret key can derive, for the
  // gateway's fresh nonce: the board is who its Hello claimed, and this is not a replay. Its
  // content must be that Hello again (now authenticated).
  if (!uplink_.ParseFromArray(payload_.data(), static_cast<int>(payload_size))) return Drop(DropReason::kDecodeError);
  const v1::Hello* hello = nullptr;
  for (const v1::UplinkMessage& m : uplink_.items()) {
    if (m.item_case() == v1::UplinkMessage::kHello) hello = &m.hello();
  }
  if (hello == nullptr || hello->device_id() != h.device_id || hello->public_key().size() != kPublicKeyBytes ||
      std::memcmp(hello->public_key().data(), hs.board_public.data(), kPublicKeyBytes) != 0) {
    return Drop(DropReason::kBadProof);
  }
  std::optional<DeviceRole> role;
  if (hello->role() == v1::ROLE_TAG) role = DeviceRole::kTag;
  if (hello->role() == v1::ROLE_ANCHOR) role = DeviceRole::kAnchor;
  auto it = devices_.find(h.device_id);
  if (it != devices_.end() && it->second.record.state != DeviceState::kPending) {
    Device& dev = it->second;
    // The key was checked at the Hello; an operator may have changed the device since.
    if (dev.record.public_key != hs.board_public) return Drop(DropReason::kKeyMismatch);
    if (dev.record.state == DeviceState::kRejected) return Drop(DropReason::kRejectedDevice);
    EstablishSession(dev, hs, h.counter, from);
    dev.hello_role = role;
    if (hello->firmware_version() != dev.record.firmware_version) {
      dev.record.firmware_version = hello->firmware_version();
      const int64_t seen_ms = std::chrono::duration_cast<std::chrono::milliseconds>(
                                  std::chrono::system_clock::now().time_since_epoch()).count();
      touches_.push_back(Touch{h.device_id, seen_ms, hello->firmware_version()});
    }
    SendWelcome(dev, v1::ENROLLMENT_RESULT_ACCEPTED);
    StartPush(dev, now_ns);
    return;
  }
  DeviceHello dh;
  dh.device_id = h.device_id;
  dh.public_key = hs.board_public;
  dh.firmware_version = hello->firmware_version();
  dh.hardware_revision = std::to_string(hello->hardware_revision());
  dh.role = role;
  dh.seen_at_ms = std::chrono::duration_cast<std::chrono::milliseconds>(
                      std::chrono::system_clock::now().time_since_epoch()).count();
  const bool same = it != devices_.end() && it->second.record.public_key == dh.public_key &&
                    it->second.record.firmware_version == dh.firmware_version;
  if (same) {
    Device& dev = it->second;
    EstablishSession(dev, hs, h.counter, from);
    dev.hello_role = role;
    AfterPendingHello(dev);
    return;
  }
  if (it == devices_.end() && pending_count_ + hello_in_flight_.size() >= options_.max_pending_devices) {
    return Drop(DropReason::kPendingLimit);
  }
  // New board, or a pending one with another key or firmware: store it (durable) on the store
  // thread, then carry on in PendingHelloStored. Proofs of the board meanwhile are ignored.
  if (!hello_in_flight_.insert(h.device_id).second) return;
  StoreThen([dh](Store& s) { return s.UpsertDevicePending(dh); },
            [this, dh, hs, counter = h.counter, from](Result<DeviceUpsert> up) {
              PendingHelloStored(dh, hs, counter, from, std::move(up));
            });
}

void Gateway::PendingHelloStored(const DeviceHello& dh, const PendingHandshake& hs, uint64_t proof_counter,
                                 const PeerAddress& from, Result<DeviceUpsert> up) {
  PendingHandshake keys = hs;  // wiped below
  hello_in_flight_.erase(dh.device_id);
  if (!up.ok()) {
    spdlog::warn("device {:#018x}: {}", dh.device_id, up.status().ToString());
    WipeKey(&keys.keys.rx);
    WipeKey(&keys.keys.tx);
    return Drop(up.status().code() == StatusCode::kFailedPrecondition ? DropReason::kKeyMismatch
                                                                      : DropReason::kStoreError);
  }
  auto it = devices_.find(dh.device_id);
  if (it == devices_.end()) {
    Device dev;
    dev.backoff = RetryBackoff(options_.backoff, 0x9E3779B97F4A7C15ull ^ dh.device_id);
    it = devices_.emplace(dh.device_id, std::move(dev)).first;
    if (up->device.state == DeviceState::kPending) ++pending_count_;
  }
  Device& dev = it->second;
  dev.record = up->device;
  if (up->created) {
    spdlog::info("device {:#018x} ({}, firmware {}) pending approval, key fingerprint {}", dh.device_id,
                 dh.role ? DeviceRoleName(*dh.role) : "no role", dh.firmware_version,
                 FingerprintOf(dh.public_key).data());
  }
  dev.hello_role = dh.role;
  if (dev.record.state == DeviceState::kPending && dev.record.public_key == keys.board_public) {
    EstablishSession(dev, keys, proof_counter, from);
    AfterPendingHello(dev);
  }
  WipeKey(&keys.keys.rx);
  WipeKey(&keys.keys.tx);
}

void Gateway::EstablishSession(Device& dev, const PendingHandshake& hs, uint64_t proof_counter,
                               const PeerAddress& from) {
  dev.opener.SetSession(dev.record.device_id, hs.keys.rx);  // fresh replay window
  dev.opener.replay_window().Accept(proof_counter);
  dev.sealer.emplace(Direction::kDownlink, dev.record.device_id, hs.keys.tx, 1);
  dev.endpoint = from;  // the proof authenticated
  dev.session = true;
  sessions_established_->Increment();
}

bool Gateway::AutoApproveAllowed(uint64_t id, int64_t now_ns) {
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

void Gateway::AfterPendingHello(Device& dev) {
  const uint64_t id = dev.record.device_id;
  if (static_cast<EnrollMode>(enroll_mode_.load()) == EnrollMode::kAuto && AutoApproveAllowed(id, NowNs())) {
    EnqueueControl([this, id](Done done) {
      auto it = devices_.find(id);
      if (it == devices_.end() || it->second.record.state != DeviceState::kPending) return done(ControlReply{});
      Approve(id, it->second.hello_role, [this, id, done](Result<ControlReply> r) {
        if (r.ok()) {
          auto_approvals_->Increment();
          spdlog::warn("enroll=auto: device {:#018x} approved without an operator", id);
        } else {
          spdlog::warn("auto-approve of {:#018x} failed: {}", id, r.status().message());
          auto d = devices_.find(id);
          if (d != devices_.end() && d->second.record.state == DeviceState::kPending) {
            SendWelcome(d->second, v1::ENROLLMENT_RESULT_PENDING);
          }
        }
        done(r);
      });
    });
    return;
  }
  // Tell the board it waits for an operator (sealed in its session; its uplinks stay ignored until
  // approval), so that it keeps asking at its slower pending pace.
  SendWelcome(dev, v1::ENROLLMENT_RESULT_PENDING);
}

void Gateway::Approve(uint64_t id, std::optional<DeviceRole> role, Done done) {
  auto it = devices_.find(id);
  if (it == devices_.end()) return done(Status(StatusCode::kNotFound, "no such device"));
  Device& dev = it->second;
  const DeviceRole want = role ? *role : dev.hello_role ? *dev.hello_role : dev.record.role.value_or(DeviceRole::kTag);
  if (dev.record.state == DeviceState::kApproved && dev.record.role == want) return done(ControlReply{});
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
    if (!free) return done(Status(StatusCode::kResourceExhausted, "no free UWB short address"));
    address = *free;
  }
  StoreThen([id, address, want](Store& s) { return s.ApproveDevice(id, address, want); },
            [this, id, want, address, done = std::move(done)](Result<DeviceRecord> r) {
              if (!r.ok()) return done(r.status());
              Device& dev = devices_.at(id);
              if (dev.record.state == DeviceState::kPending && pending_count_ > 0) --pending_count_;
              dev.record = *r;
              spdlog::info("device {:#018x} approved as {} with short address {:#06x}", id, DeviceRoleName(want),
                           address);
              // With a session the board hears it now; without one (uwbd restarted since its Hello)
              // it is welcomed at its next handshake.
              if (dev.session) SendWelcome(dev, v1::ENROLLMENT_RESULT_ACCEPTED);
              // A new tag changes the TDMA plan, a new anchor board the anchor list: maybe a new revision.
              ApplyAnchorTable();
              RebuildConfig([this, id, done](Result<ControlReply> rr) {
                if (rr.ok()) StartPush(devices_.at(id), NowNs());
                done(rr);
              });
            });
}

void Gateway::Reject(uint64_t id, Done done) {
  if (devices_.find(id) == devices_.end()) return done(Status(StatusCode::kNotFound, "no such device"));
  StoreThen([id](Store& s) { return s.RejectDevice(id); },
            [this, id, done = std::move(done)](Result<DeviceRecord> r) {
              if (!r.ok()) return done(r.status());
              Device& dev = devices_.at(id);
              if (dev.record.state == DeviceState::kPending && pending_count_ > 0) --pending_count_;
              dev.record = *r;
              if (dev.session) SendWelcome(dev, v1::ENROLLMENT_RESULT_REJECTED);
              dev.opener.ClearSession();
              dev.sealer.reset();
              dev.session = false;
              dev.backoff.Stop();
              estimator_.Forget(id);
              spdlog::info("device {:#018x} rejected", id);
              ApplyAnchorTable();
              RebuildConfig(done);
            });
}

Result<ControlReply> Gateway::Command(uint64_t id, BoardCommand command, uint32_t duration_ms) {
  auto it = devices_.find(id);
  if (it == devices_.end()) return Status(StatusCode::kNotFound, "no such device");
  Device& dev = it->second;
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
  c->set_type(command == BoardCommand::kIdentify ? v1::COMMAND_TYPE_IDENTIFY : v1::COMMAND_TYPE_REBOOT);
  c->set_duration_ms(duration_ms);
  if (!SendDownlink(dev, downlink_)) return Status(StatusCode::kUnavailable, "sending the command failed");
  commands_sent_->Increment();
  spdlog::info("device {:#018x}: command {} {} ({} ms) sent", id, last_command_id_,
               command == BoardCommand::kIdentify ? "identify" : "reboot", duration_ms);
  ControlReply r;
  r.command_id = last_command_id_;
  return r;
}

void Gateway::HandleCommandAck(Device& dev, const v1::CommandAck& ack) {
  const size_t i = size_t(ack.result()) < command_acks_.size() ? size_t(ack.result()) : 0;
  command_acks_[i]->Increment();
  spdlog::info("device {:#018x}: command {} acked: {}", dev.record.device_id, ack.command_id(),
               v1::CommandResult_Name(ack.result()));
}

bool Gateway::SendDownlink(Device& dev, const v1::Downlink& msg) {
  if (!dev.sealer || !dev.endpoint.valid()) return false;
  const size_t n = msg.ByteSizeLong();
  if (n > kMaxSealedPayloadBytes || !msg.SerializeToArray(tx_payload_.data(), static_cast<int>(n))) return false;
  const Result<size_t> sealed = dev.sealer->Seal(std::span<const uint8_t>(tx_payload_.data(), n), tx_frame_);
  if (!sealed.ok()) return false;
  return udp_.Send(std::span<const uint8_t>(tx_frame_.data(), sealed.value()), dev.endpoint);
}

void Gateway::SendWelcome(Device& dev, v1::EnrollmentResult result) {
  downlink_.Clear();
  v1::Welcome* w = downlink_.add_items()->mutable_welcome();
  w->set_result(result);
  if (result == v1::ENROLLMENT_RESULT_ACCEPTED) {
    w->set_short_address(dev.record.short_address.value_or(0));
    w->set_role(dev.record.role == DeviceRole::kAnchor ? v1::ROLE_ANCHOR : v1::ROLE_TAG);
  }
  SendDownlink(dev, downlink_);
}

// ---- survey and config ----

namespace {

struct AnchorOutcome {
  Result<ControlReply> result;
  std::vector<AnchorRecord> anchors;  // the survey after the change (when OK)
};

AnchorOutcome ListAfter(Store& s, Result<ControlReply> r) {
  AnchorOutcome out{std::move(r), {}};
  if (!out.result.ok()) return out;
  auto list = s.ListAnchors();
  if (!list.ok()) out.result = Status(StatusCode::kInternal, "store: " + list.status().ToString());
  else out.anchors = std::move(list).value();
  return out;
}

Result<ControlReply> EditAnchor(Store& store, const AnchorEdit& e) {
  auto existing = store.GetAnchor(e.id);
  if (existing.ok()) {
    AnchorPatch p;
    p.x_m = e.x_m;
    p.y_m = e.y_m;
    p.z_m = e.z_m;
    p.antenna_delay_ticks = e.antenna_delay_ticks;
    p.device_id = e.device_id;
    auto r = store.UpdateAnchor(e.id, p, e.who);
    if (!r.ok()) return r.status();
    return ControlReply{};
  }
  if (existing.status().code() != StatusCode::kNotFound) return existing.status();
  if (!e.x_m || !e.y_m || !e.z_m) return Status(StatusCode::kInvalidArgument, "a new anchor needs x, y and z");
  AnchorFields f;
  f.id = e.id;
  f.x_m = *e.x_m;
  f.y_m = *e.y_m;
  f.z_m = *e.z_m;
  if (e.antenna_delay_ticks) f.antenna_delay_ticks = *e.antenna_delay_ticks;
  if (e.device_id) f.device_id = *e.device_id;
  f.method = "api";
  auto r = store.AddAnchor(f, e.who);
  if (!r.ok()) return r.status();
  return ControlReply{};
}

}  // namespace

void Gateway::ApplyAnchorEdit(const AnchorEdit& e, Done done) {
  StoreThen([e](Store& s) { return ListAfter(s, EditAnchor(s, e)); },
            [this, done = std::move(done)](AnchorOutcome out) {
              if (!out.result.ok()) return done(out.result);
              anchors_ = std::move(out.anchors);
              ApplyAnchorTable();
              RebuildConfig(done);
            });
}

void Gateway::ApplyAnchorDelete(const std::string& id, Done done) {
  StoreThen(
      [id](Store& s) {
        const Status st = s.DeleteAnchor(id, "api");
        return ListAfter(s, st.ok() ? Result<ControlReply>(ControlReply{}) : Result<ControlReply>(st));
      },
      [this, done = std::move(done)](AnchorOutcome out) {
        if (!out.result.ok()) return done(out.result);
        anchors_ = std::move(out.anchors);
        ApplyAnchorTable();
        RebuildConfig(done);
      });
}

void Gateway::ApplySiteSettings(const std::string& json, Done done) {
  SiteSettings s = site_;
  if (Status st = SiteSettingsFromJson(json, &s); !st.ok()) return done(st);
  // What the API accepts the boards accept: run the boards' own check on what would be pushed.
  if (ConfigCandidate c; BuildConfig(s, &c)) {
    if (const Status b = BoardAcceptance(ForDevice(c.config, 1, 0)); !b.ok()) {
      return done(Status(StatusCode::kInvalidArgument,
                         std::string("the boards would refuse these settings: ") + b.message()));
    }
  }
  StoreThen([value = SiteSettingsToJson(s)](Store& st) { return st.SetSetting("site", value, "api"); },
            [this, s, done = std::move(done)](Status st) {
              if (!st.ok()) return done(st);
              site_ = s;
              estimator_.SetFilterSettings(site_.filter);
              RebuildConfig(done);
            });
}

const Gateway::Device* Gateway::AnchorBoard(const AnchorRecord& a) const {
  if (!a.fields.device_id) return nullptr;
  auto d = devices_.find(*a.fields.device_id);
  if (d == devices_.end() || d->second.record.state != DeviceState::kApproved || !d->second.record.short_address) {
    return nullptr;
  }
  // A row stored before the shared limits existed may hold values every board refuses.
  const AnchorVerdict v = CheckAnchorValues(AnchorValues{a.fields.x_m, a.fields.y_m, a.fields.z_m,
                                                         a.fields.antenna_delay_ticks, 0});
  if (!v.ok()) {
    spdlog::warn("anchor {} left out of the config: {}", a.fields.id, v.status.message());
    return nullptr;
  }
  return &d->second;
}

void Gateway::ApplyAnchorTable() {
  std::vector<EstimatorAnchor> table;
  for (const AnchorRecord& a : anchors_) {
    const Device* d = AnchorBoard(a);
    if (d == nullptr) continue;
    table.push_back(EstimatorAnchor{*d->record.short_address, *a.fields.device_id,
                                    Vector3(a.fields.x_m, a.fields.y_m, a.fields.z_m), 0});
  }
  estimator_.SetAnchors(table);
}

bool Gateway::BuildConfig(const SiteSettings& site, ConfigCandidate* out) const {
  std::vector<ConfigAnchor> anchors;
  for (const AnchorRecord& a : anchors_) {
    const Device* d = AnchorBoard(a);
    if (d == nullptr) continue;
    anchors.push_back(ConfigAnchor{*d->record.short_address, a.fields.x_m, a.fields.y_m, a.fields.z_m,
                                   a.fields.antenna_delay_ticks, 0});
  }
  uint32_t tags = 0;
  for (const auto& [id, d] : devices_) {
    if (d.record.state == DeviceState::kApproved && d.record.role == DeviceRole::kTag) ++tags;
  }
  out->config = BuildSiteConfig(site, anchors, tags, &out->plan);
  out->bytes = out->config.SerializeAsString();
  if (revision_ != 0 && out->bytes == site_config_bytes_) return false;
  out->anchors = anchors.size();
  out->tags = tags;
  out->summary = "{\"anchors\":" + std::to_string(anchors.size()) + ",\"tags\":" + std::to_string(tags) +
                 ",\"slot_length_us\":" + std::to_string(out->plan.slot_length_us) +
                 ",\"superframe_period_us\":" + std::to_string(out->plan.superframe_period_us) + "}";
  return true;
}

void Gateway::AdoptRevision(int64_t revision, ConfigCandidate&& c) {
  revision_ = revision;
  site_config_ = std::move(c.config);
  site_config_bytes_ = std::move(c.bytes);
  revision_metric_->Set(double(revision_));
  spdlog::info("config revision {}: {} anchors, {} tags, slot {} us, superframe {} us", revision_, c.anchors, c.tags,
               c.plan.slot_length_us, c.plan.superframe_period_us);
  EnsurePushes(NowNs());
}

void Gateway::RebuildConfig(Done done) {
  auto c = std::make_shared<ConfigCandidate>();
  if (!BuildConfig(site_, c.get())) return done(ControlReply{});
  StoreThen(
      [c](Store& s) {
        return s.CreateConfigRevision(
            std::span<const uint8_t>(reinterpret_cast<const uint8_t*>(c->bytes.data()), c->bytes.size()), c->summary,
            "uwbd", "site change");
      },
      [this, c, done = std::move(done)](Result<int64_t> rev) {
        if (!rev.ok()) return done(Status(StatusCode::kInternal, "store: " + rev.status().ToString()));
        AdoptRevision(*rev, std::move(*c));
        done(ControlReply{});
      });
}

uint32_t Gateway::SlotOf(const Device& dev) const {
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

void Gateway::StartPush(Device& dev, int64_t now_ns) {
  if (revision_ == 0 || dev.record.state != DeviceState::kApproved || !dev.session) return;
  if (dev.refused_revision == revision_) return;
  dev.pushing_revision = revision_;
  SendPush(dev);
  dev.backoff.Start(now_ns);
  pushing_.insert(dev.record.device_id);
}

void Gateway::SendPush(Device& dev) {
  downlink_.Clear();
  *downlink_.add_items()->mutable_config_push() =
      ForDevice(site_config_, static_cast<uint32_t>(dev.pushing_revision), SlotOf(dev));
  if (SendDownlink(dev, downlink_)) pushes_sent_->Increment();
}

void Gateway::EnsurePushes(int64_t now_ns) {
  for (auto& [id, dev] : devices_) {
    if (dev.record.state != DeviceState::kApproved) continue;
    if (dev.record.acked_revision.value_or(0) >= revision_) continue;
    if (dev.pushing_revision == revision_ && dev.backoff.active()) continue;
    StartPush(dev, now_ns);
  }
}

void Gateway::HandleConfigAck(Device& dev, const v1::ConfigAck& ack, int64_t now_ns) {
  (void)now_ns;
  const int64_t rev = ack.revision();
  const uint64_t id = dev.record.device_id;
  acks_->Increment();
  if (ack.result() == v1::CONFIG_RESULT_APPLIED) {
    if (rev == dev.pushing_revision) dev.backoff.Stop();
    if (dev.record.acked_revision.value_or(0) >= rev) return;  // repeated ack
    StoreThen([id, rev](Store& s) { return s.SetAckedRevision(id, rev, ConfigOutcome::kAccepted); },
              [this, id, rev](Result<DeviceRecord> r) {
                if (!r.ok()) {
                  spdlog::warn("device {:#018x}: recording ack of revision {}: {}", id, rev, r.status().ToString());
                  return;
                }
                Device& d = devices_.at(id);
                d.record = *r;
                d.refused_revision = 0;
              });
    return;
  }
  if (dev.refused_revision == rev) return;
  const char* what = ack.result() == v1::CONFIG_RESULT_STALE ? "stale" : ack.result() == v1::CONFIG_RESULT_INVALID
                                                                             ? "invalid"
                                                                             : "unsupported";
  const std::string detail = std::string(what) + (ack.error_detail().empty() ? "" : ": " + ack.error_detail());
  refused_->Increment();
  spdlog::warn("device {:#018x} refused config revision {}: {}", id, rev, detail);
  if (rev == dev.pushing_revision) dev.backoff.Stop();
  dev.refused_revision = rev;
  StoreThen([id, rev, detail](Store& s) { return s.SetAckedRevision(id, rev, ConfigOutcome::kRefused, detail); },
            [this, id](Result<DeviceRecord> r) {
              if (r.ok()) devices_.at(id).record = *r;
            });
}

void Gateway::HandleHeartbeat(Device& dev, const v1::Heartbeat& hb, int64_t now_ns) {
  dev.reported_revision = hb.config_revision();
  // A board that rebooted into an older stored config, or lost the push: push again.
  if (revision_ != 0 && hb.config_revision() < revision_ && dev.refused_revision != revision_ &&
      !(dev.pushing_revision == revision_ && dev.backoff.active())) {
    StartPush(dev, now_ns);
  }
}

}  // namespace uwb
