// Gateway: enrollment, sessions, survey and config push (see gateway.h).
#include <spdlog/spdlog.h>

#include <algorithm>
#include <boost/asio/post.hpp>
#include <chrono>

#include "daemon/devices/short_address.h"
#include "daemon/ingest/gateway.h"
#include "daemon/metrics/metrics_registry.h"

namespace uwb {
namespace {

int64_t NowNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

ControlResult FromStore(const StoreStatus& s) { return ControlResult{s.code(), s.message(), 0}; }

}  // namespace

template <typename F>
std::future<ControlResult> Gateway::Post(F&& work) {
  auto promise = std::make_shared<std::promise<ControlResult>>();
  std::future<ControlResult> future = promise->get_future();
  boost::asio::post(io_, [this, promise, work = std::forward<F>(work)]() mutable {
    ControlResult r = work();
    if (r.revision == 0) r.revision = revision_;
    promise->set_value(std::move(r));
  });
  return future;
}

void Gateway::RunOnStore(std::function<void(Store&)> work) {
  boost::asio::post(io_, [this, work = std::move(work)] { work(*store_); });
}

std::future<ControlResult> Gateway::ApproveDevice(uint64_t device_id, std::optional<DeviceRole> role) {
  return Post([this, device_id, role] { return Approve(device_id, role, NowNs()); });
}
std::future<ControlResult> Gateway::RejectDevice(uint64_t device_id) {
  return Post([this, device_id] { return Reject(device_id); });
}
std::future<ControlResult> Gateway::UpsertAnchor(const AnchorEdit& edit) {
  return Post([this, edit] { return ApplyAnchorEdit(edit); });
}
std::future<ControlResult> Gateway::DeleteAnchor(const std::string& anchor_id) {
  return Post([this, anchor_id] { return ApplyAnchorDelete(anchor_id); });
}
std::future<ControlResult> Gateway::SetSiteSettings(const std::string& json) {
  return Post([this, json] { return ApplySiteSettings(json); });
}

// ---- sessions and enrollment ----

bool Gateway::InstallSession(Device& dev) {
  SessionKeys keys;
  if (!GatewaySessionKeys(key_, dev.record.public_key, &keys).ok()) return false;
  dev.opener.SetSession(dev.record.device_id, keys.rx, /*keep_replay_state=*/true);
  if (!dev.sealer) {
    dev.sealer.emplace(Direction::kDownlink, dev.record.device_id, keys.tx, (downlink_epoch_ << 32) | 1);
  }
  WipeKey(&keys.rx);
  WipeKey(&keys.tx);
  dev.session = true;
  return true;
}

void Gateway::HandleHello(const FrameHeader& h, const v1::Hello& hello, const PeerAddress& from, int64_t now_ns) {
  if (hello.device_id() != h.device_id || hello.public_key().size() != kPublicKeyBytes) {
    return Drop(DropReason::kBadHello);
  }
  PublicKey pk;
  std::memcpy(pk.data(), hello.public_key().data(), pk.size());
  std::optional<DeviceRole> role;
  if (hello.role() == v1::ROLE_TAG) role = DeviceRole::kTag;
  if (hello.role() == v1::ROLE_ANCHOR) role = DeviceRole::kAnchor;
  auto it = devices_.find(h.device_id);
  if (it != devices_.end() && it->second.record.state != DeviceState::kPending) {
    Device& dev = it->second;
    if (dev.record.public_key != pk) {
      spdlog::warn("device {:#018x}: Hello with a different key (fingerprint {}); ignored, re-enrolment needs "
                   "an operator",
                   h.device_id, FingerprintOf(pk).data());
      return Drop(DropReason::kKeyMismatch);
    }
    if (dev.record.state == DeviceState::kRejected) return Drop(DropReason::kRejectedDevice);
    // Approved board rebooted: Welcome and the current config again.
    dev.endpoint = from;
    dev.hello_role = role;
    if (hello.firmware_version() != dev.record.firmware_version) {
      dev.record.firmware_version = hello.firmware_version();
      store_->TouchDevice(h.device_id, now_ns / 1'000'000, hello.firmware_version());
      devices_dirty_ = true;
    }
    if (!dev.session && !InstallSession(dev)) return Drop(DropReason::kBadHello);
    SendWelcome(dev, v1::ENROLLMENT_RESULT_ACCEPTED);
    StartPush(dev, now_ns);
    return;
  }
  if (it == devices_.end() && pending_count_ >= options_.max_pending_devices) return Drop(DropReason::kPendingLimit);
  DeviceHello dh;
  dh.device_id = h.device_id;
  dh.public_key = pk;
  dh.firmware_version = hello.firmware_version();
  dh.hardware_revision = std::to_string(hello.hardware_revision());
  dh.role = role;
  dh.seen_at_ms = std::chrono::duration_cast<std::chrono::milliseconds>(
                      std::chrono::system_clock::now().time_since_epoch()).count();
  const bool same = it != devices_.end() && it->second.record.public_key == pk &&
                    it->second.record.firmware_version == dh.firmware_version;
  if (!same) {
    auto up = store_->UpsertDevicePending(dh);
    if (!up.ok()) {
      spdlog::warn("device {:#018x}: {}", h.device_id, up.status().ToString());
      return Drop(up.status().code() == StatusCode::kFailedPrecondition ? DropReason::kKeyMismatch
                                                                        : DropReason::kStoreError);
    }
    if (it == devices_.end()) {
      Device dev;
      dev.backoff = RetryBackoff(options_.backoff, 0x9E3779B97F4A7C15ull ^ h.device_id);
      it = devices_.emplace(h.device_id, std::move(dev)).first;
      ++pending_count_;
    }
    it->second.record = up->device;
    devices_dirty_ = true;
    if (up->created) {
      spdlog::info("device {:#018x} ({}, firmware {}) pending approval, key fingerprint {}", h.device_id,
                   role ? DeviceRoleName(*role) : "no role", dh.firmware_version, FingerprintOf(pk).data());
    }
  }
  Device& dev = it->second;
  dev.endpoint = from;
  dev.hello_role = role;
  if (static_cast<EnrollMode>(enroll_mode_.load()) == EnrollMode::kAuto) {
    const ControlResult r = Approve(h.device_id, role, now_ns);
    if (!r.ok()) spdlog::warn("auto-approve of {:#018x} failed: {}", h.device_id, r.message);
  }
}

ControlResult Gateway::Approve(uint64_t id, std::optional<DeviceRole> role, int64_t now_ns) {
  auto it = devices_.find(id);
  if (it == devices_.end()) return {StatusCode::kNotFound, "no such device", 0};
  Device& dev = it->second;
  const DeviceRole want = role ? *role : dev.hello_role ? *dev.hello_role : dev.record.role.value_or(DeviceRole::kTag);
  if (dev.record.state == DeviceState::kApproved && dev.record.role == want) return {};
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
    if (!free) return {StatusCode::kResourceExhausted, "no free UWB short address", 0};
    address = *free;
  }
  const bool was_pending = dev.record.state == DeviceState::kPending;
  auto r = store_->ApproveDevice(id, address, want);
  if (!r.ok()) return FromStore(r.status());
  dev.record = *r;
  if (was_pending && pending_count_ > 0) --pending_count_;
  devices_dirty_ = true;
  spdlog::info("device {:#018x} approved as {} with short address {:#06x}", id, DeviceRoleName(want), address);
  if (!InstallSession(dev)) return {StatusCode::kInvalidArgument, "device public key not usable", 0};
  if (dev.endpoint.valid()) SendWelcome(dev, v1::ENROLLMENT_RESULT_ACCEPTED);
  std::string error;
  // A new tag changes the TDMA plan, a new anchor board the anchor list: maybe a new revision.
  ReloadAnchors(&error);
  if (!RebuildConfig(&error)) return {StatusCode::kInternal, error, 0};
  StartPush(dev, now_ns);
  return {};
}

ControlResult Gateway::Reject(uint64_t id) {
  auto it = devices_.find(id);
  if (it == devices_.end()) return {StatusCode::kNotFound, "no such device", 0};
  const bool was_pending = it->second.record.state == DeviceState::kPending;
  auto r = store_->RejectDevice(id);
  if (!r.ok()) return FromStore(r.status());
  Device& dev = it->second;
  dev.record = *r;
  if (was_pending && pending_count_ > 0) --pending_count_;
  if (dev.session) SendWelcome(dev, v1::ENROLLMENT_RESULT_REJECTED);
  dev.opener.ClearSession();
  dev.session = false;
  dev.backoff.Stop();
  estimator_.Forget(id);
  latest_.erase(id);
  devices_dirty_ = true;
  spdlog::info("device {:#018x} rejected", id);
  std::string error;
  ReloadAnchors(&error);
  if (!RebuildConfig(&error)) return {StatusCode::kInternal, error, 0};
  return {};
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

ControlResult Gateway::ApplyAnchorEdit(const AnchorEdit& e) {
  auto existing = store_->GetAnchor(e.id);
  if (existing.ok()) {
    AnchorPatch p;
    p.x_m = e.x_m;
    p.y_m = e.y_m;
    p.z_m = e.z_m;
    p.antenna_delay_ticks = e.antenna_delay_ticks;
    p.device_id = e.device_id;
    auto r = store_->UpdateAnchor(e.id, p, e.who);
    if (!r.ok()) return FromStore(r.status());
  } else if (existing.status().code() == StatusCode::kNotFound) {
    if (!e.x_m || !e.y_m || !e.z_m) return {StatusCode::kInvalidArgument, "a new anchor needs x, y and z", 0};
    AnchorFields f;
    f.id = e.id;
    f.x_m = *e.x_m;
    f.y_m = *e.y_m;
    f.z_m = *e.z_m;
    if (e.antenna_delay_ticks) f.antenna_delay_ticks = *e.antenna_delay_ticks;
    if (e.device_id) f.device_id = *e.device_id;
    f.method = "api";
    auto r = store_->AddAnchor(f, e.who);
    if (!r.ok()) return FromStore(r.status());
  } else {
    return FromStore(existing.status());
  }
  std::string error;
  if (!ReloadAnchors(&error) || !RebuildConfig(&error)) return {StatusCode::kInternal, error, 0};
  return {};
}

ControlResult Gateway::ApplyAnchorDelete(const std::string& id) {
  if (auto st = store_->DeleteAnchor(id, "api"); !st.ok()) return FromStore(st);
  std::string error;
  if (!ReloadAnchors(&error) || !RebuildConfig(&error)) return {StatusCode::kInternal, error, 0};
  return {};
}

ControlResult Gateway::ApplySiteSettings(const std::string& json) {
  SiteSettings s = site_;
  std::string error;
  if (!SiteSettingsFromJson(json, &s, &error)) return {StatusCode::kInvalidArgument, error, 0};
  if (auto st = store_->SetSetting("site", SiteSettingsToJson(s), "api"); !st.ok()) return FromStore(st);
  site_ = s;
  estimator_.SetFilterSettings(site_.filter);
  if (!RebuildConfig(&error)) return {StatusCode::kInternal, error, 0};
  return {};
}

bool Gateway::ReloadAnchors(std::string* error) {
  auto list = store_->ListAnchors();
  if (!list.ok()) {
    *error = "store: " + list.status().ToString();
    return false;
  }
  anchors_ = std::move(list).value();
  std::vector<EstimatorAnchor> table;
  for (const AnchorRecord& a : anchors_) {
    if (!a.fields.device_id) continue;
    auto d = devices_.find(*a.fields.device_id);
    if (d == devices_.end() || d->second.record.state != DeviceState::kApproved || !d->second.record.short_address) {
      continue;
    }
    table.push_back(EstimatorAnchor{*d->second.record.short_address, *a.fields.device_id,
                                    Vector3(a.fields.x_m, a.fields.y_m, a.fields.z_m), 0});
  }
  estimator_.SetAnchors(table);
  anchors_dirty_ = true;
  return true;
}

bool Gateway::RebuildConfig(std::string* error) {
  std::vector<ConfigAnchor> anchors;
  for (const AnchorRecord& a : anchors_) {
    if (!a.fields.device_id) continue;
    auto d = devices_.find(*a.fields.device_id);
    if (d == devices_.end() || d->second.record.state != DeviceState::kApproved || !d->second.record.short_address) {
      continue;
    }
    anchors.push_back(ConfigAnchor{*d->second.record.short_address, a.fields.x_m, a.fields.y_m, a.fields.z_m,
                                   a.fields.antenna_delay_ticks, 0});
  }
  uint32_t tags = 0;
  for (const auto& [id, d] : devices_) {
    if (d.record.state == DeviceState::kApproved && d.record.role == DeviceRole::kTag) ++tags;
  }
  TdmaPlan plan;
  v1::ConfigPush site = BuildSiteConfig(site_, anchors, tags, &plan);
  std::string bytes = site.SerializeAsString();
  if (revision_ != 0 && bytes == site_config_bytes_) return true;
  const std::string summary = "{\"anchors\":" + std::to_string(anchors.size()) + ",\"tags\":" + std::to_string(tags) +
                              ",\"slot_length_us\":" + std::to_string(plan.slot_length_us) +
                              ",\"superframe_period_us\":" + std::to_string(plan.superframe_period_us) + "}";
  auto rev = store_->CreateConfigRevision(std::span<const uint8_t>(reinterpret_cast<const uint8_t*>(bytes.data()),
                                                                   bytes.size()),
                                          summary, "uwbd", "site change");
  if (!rev.ok()) {
    *error = "store: " + rev.status().ToString();
    return false;
  }
  revision_ = *rev;
  site_config_ = std::move(site);
  site_config_bytes_ = std::move(bytes);
  revision_metric_->Set(double(revision_));
  spdlog::info("config revision {}: {} anchors, {} tags, slot {} us, superframe {} us", revision_, anchors.size(),
               tags, plan.slot_length_us, plan.superframe_period_us);
  EnsurePushes(NowNs());
  devices_dirty_ = true;
  return true;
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
  if (revision_ == 0 || dev.record.state != DeviceState::kApproved || !dev.endpoint.valid()) return;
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
  acks_->Increment();
  if (ack.result() == v1::CONFIG_RESULT_APPLIED) {
    if (rev == dev.pushing_revision) dev.backoff.Stop();
    if (dev.record.acked_revision.value_or(0) >= rev) return;  // repeated ack
    auto r = store_->SetAckedRevision(dev.record.device_id, rev, ConfigOutcome::kAccepted);
    if (!r.ok()) {
      spdlog::warn("device {:#018x}: recording ack of revision {}: {}", dev.record.device_id, rev,
                   r.status().ToString());
      return;
    }
    dev.record = *r;
    dev.refused_revision = 0;
    devices_dirty_ = true;
    return;
  }
  if (dev.refused_revision == rev) return;
  const char* what = ack.result() == v1::CONFIG_RESULT_STALE ? "stale" : ack.result() == v1::CONFIG_RESULT_INVALID
                                                                             ? "invalid"
                                                                             : "unsupported";
  const std::string detail = std::string(what) + (ack.error_detail().empty() ? "" : ": " + ack.error_detail());
  refused_->Increment();
  spdlog::warn("device {:#018x} refused config revision {}: {}", dev.record.device_id, rev, detail);
  if (rev == dev.pushing_revision) dev.backoff.Stop();
  dev.refused_revision = rev;
  auto r = store_->SetAckedRevision(dev.record.device_id, rev, ConfigOutcome::kRefused, detail);
  if (r.ok()) dev.record = *r;
  devices_dirty_ = true;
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
