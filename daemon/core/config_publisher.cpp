#include "daemon/core/config_publisher.h"

#include <spdlog/spdlog.h>

#include <map>
#include <memory>

#include "core/geometry/anchor_limits.h"
#include "daemon/configpush/config_parts.h"
#include "daemon/configpush/board_acceptance.h"
#include "daemon/metrics/metrics_registry.h"
#include "daemon/store/site_layout.h"

namespace uwb {
namespace {

constexpr const char* kSiteKey = "site";
constexpr uint64_t kBackoffSeed = 0x9E3779B97F4A7C15ull;

std::span<const uint8_t> Bytes(const std::string& s) {
  return std::span<const uint8_t>(reinterpret_cast<const uint8_t*>(s.data()), s.size());
}

}  // namespace

Result<SurveySnapshot> LoadSurvey(Store& store) {
  SurveySnapshot out;
  auto anchors = store.ListAnchors();
  if (!anchors.ok()) return anchors.status();
  auto sites = store.ListSites();
  if (!sites.ok()) return sites.status();
  out.anchors = std::move(anchors).value();
  out.sites = std::move(sites).value();
  return out;
}

namespace {

const SiteRecord* SiteOfSurvey(const std::vector<AnchorRecord>& anchors, const std::vector<SiteRecord>& sites) {
  std::map<int64_t, size_t> count;  // site id -> anchors
  for (const AnchorRecord& a : anchors) {
    if (a.fields.site_id) ++count[*a.fields.site_id];
  }
  int64_t best = 0;
  size_t best_count = 0;
  for (const auto& [id, n] : count) {  // ascending ids: a tie keeps the lower
    if (n > best_count) {
      best = id;
      best_count = n;
    }
  }
  for (const SiteRecord& s : sites) {
    if (best_count > 0 && s.id == best) return &s;
  }
  return nullptr;
}

}  // namespace

SiteBounds BoundsOfSurvey(const std::vector<AnchorRecord>& anchors, const std::vector<SiteRecord>& sites) {
  const SiteRecord* site = SiteOfSurvey(anchors, sites);
  return site != nullptr ? site->fields.bounds : SiteBounds{};
}

Status ApplyAnchorEdit(Store& store, const AnchorEdit& e) {
  auto existing = store.GetAnchor(e.id);
  if (existing.ok()) {
    AnchorPatch p;
    p.x_m = e.x_m;
    p.y_m = e.y_m;
    p.z_m = e.z_m;
    p.antenna_delay_ticks = e.antenna_delay_ticks;
    p.device_id = e.device_id;
    auto r = store.UpdateAnchor(e.id, p, e.who);
    return r.ok() ? Status::Ok() : r.status();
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
  return r.ok() ? Status::Ok() : r.status();
}

ConfigPublisher::ConfigPublisher(BackoffOptions backoff, DeviceRegistry& registry, TagTracking& tracking,
                                 TagScheduler& scheduler, StoreExecutor& store, const Clock& clock,
                                 MetricsRegistry& m)
    : backoff_(backoff),
      registry_(registry),
      tracking_(tracking),
      scheduler_(scheduler),
      store_(store),
      clock_(clock) {
  pushes_sent_ = &m.AddCounter("uwbd_config_pushes_sent_total", "ConfigPush datagrams sent (retransmissions too).");
  acks_ = &m.AddCounter("uwbd_config_acks_total", "ConfigAcks received.");
  refused_ = &m.AddCounter("uwbd_config_refused_total", "ConfigAcks refusing a revision (invalid, unsupported, stale).");
  lagging_ = &m.AddGauge("uwbd_config_lagging_devices", "Approved devices that have not acked the latest revision.");
  refused_devices_ = &m.AddGauge("uwbd_config_refused_devices", "Approved devices that refused the latest revision.");
  revision_metric_ = &m.AddGauge("uwbd_config_revision", "Latest config revision.");
}

Status ConfigPublisher::Load(Store& store, const Now& now) {
  if (auto s = store.GetSetting(kSiteKey); s.ok()) {
    if (const Status st = SiteSettingsFromJson(s->value_json, &site_); !st.ok()) {
      spdlog::warn("stored site settings ignored: {}", st.message());
    }
  }
  tracking_.SetFilterSettings(site_.filter);
  for (const auto& [id, dev] : registry_.devices()) {
    if (dev.record.last_config_result == ConfigOutcome::kRefused && dev.record.last_result_revision) {
      StateOf(id).refused_revision = *dev.record.last_result_revision;
    }
  }
  if (auto latest = store.LatestConfigRevision(); latest.ok()) {
    revision_ = latest->revision;
    site_config_bytes_.assign(latest->config.begin(), latest->config.end());
    site_config_.ParseFromString(site_config_bytes_);
  }
  auto survey = LoadSurvey(store);
  if (!survey.ok()) return survey.status();
  ApplySurvey(std::move(survey).value());
  if (Candidate c; BuildConfig(site_, &c)) {
    auto rev = store.CreateConfigRevision(Bytes(c.bytes), c.summary, "uwbd", "site change");
    if (!rev.ok()) return rev.status();
    AdoptRevision(*rev, std::move(c), now);
  }
  revision_metric_->Set(double(revision_));
  return Status::Ok();
}

ConfigPublisher::PushState& ConfigPublisher::StateOf(uint64_t id) {
  auto it = push_.find(id);
  if (it == push_.end()) {
    it = push_.try_emplace(id).first;
    it->second.backoff = RetryBackoff(backoff_, kBackoffSeed ^ id);
  }
  return it->second;
}

const ConfigPublisher::PushState* ConfigPublisher::push_state(uint64_t id) const {
  auto it = push_.find(id);
  return it == push_.end() ? nullptr : &it->second;
}

// ---- operator changes ----

void ConfigPublisher::ChangeSurvey(SurveyChange change, Done done) {
  StoreThen(
      store_,
      [change = std::move(change)](Store& s) -> Result<SurveySnapshot> {
        if (Status st = change(s); !st.ok()) return st;
        return LoadSurvey(s);
      },
      [this, done = std::move(done)](Result<SurveySnapshot> survey) {
        if (!survey.ok()) return done(survey.status());
        ApplySurvey(std::move(survey).value());
        RebuildConfig(done);
      });
}

void ConfigPublisher::SetSiteSettings(const std::string& json, Done done) {
  SiteSettings s = site_;
  if (Status st = SiteSettingsFromJson(json, &s); !st.ok()) return done(st);
  // What the API accepts the boards accept: run the boards' own check on what would be pushed.
  if (Candidate c; BuildConfig(s, &c)) {
    if (const Status b = BoardAcceptance(ForDevice(c.config, 1, 0)); !b.ok()) {
      return done(Status(StatusCode::kInvalidArgument,
                         std::string("the boards would refuse these settings: ") + b.message()));
    }
  }
  StoreThen(store_, [value = SiteSettingsToJson(s)](Store& st) { return st.SetSetting(kSiteKey, value, "api"); },
            [this, s, done = std::move(done)](Status st) {
              if (!st.ok()) return done(st);
              site_ = s;
              tracking_.SetFilterSettings(site_.filter);
              RebuildConfig(done);
            });
}

void ConfigPublisher::DevicesChanged(Done done) {
  ApplyAnchorTable();
  RebuildConfig(std::move(done));
}

// ---- config ----

const GatewayDevice* ConfigPublisher::AnchorBoard(const AnchorRecord& a) const {
  if (!a.fields.device_id) return nullptr;
  const GatewayDevice* d = registry_.Find(*a.fields.device_id);
  if (d == nullptr || d->record.state != DeviceState::kApproved || !d->record.short_address) return nullptr;
  // A row stored before the shared limits existed may hold values every board refuses.
  const AnchorVerdict v = CheckAnchorValues(AnchorValues{a.fields.x_m, a.fields.y_m, a.fields.z_m,
                                                         a.fields.antenna_delay_ticks, 0});
  if (!v.ok()) {
    spdlog::warn("anchor {} left out of the config: {}", a.fields.id, v.status.message());
    return nullptr;
  }
  return d;
}

void ConfigPublisher::ApplySurvey(SurveySnapshot&& survey) {
  anchors_ = std::move(survey.anchors);
  bounds_ = BoundsOfSurvey(anchors_, survey.sites);
  const SiteRecord* site = SiteOfSurvey(anchors_, survey.sites);
  std::vector<SiteWall> walls = site != nullptr ? site->fields.walls : std::vector<SiteWall>{};
  std::vector<SiteObstacle> obstacles = site != nullptr ? site->fields.obstacles : std::vector<SiteObstacle>{};
  const bool layout_changed = walls != walls_ || obstacles != obstacles_;
  walls_ = std::move(walls);
  obstacles_ = std::move(obstacles);
  // Walls and obstacles do not travel to the boards (no revision of their own), but the scheduler
  // plans with them: it is configured again for the current revision.
  if (layout_changed && revision_ != 0) ConfigureScheduler(clock_.now());
  // The server estimator uses the bounds the boards get. Ignored: BoundsOfSurvey returns only
  // bounds the store validated (an invalid stored value reads as none).
  tracking_.SetBounds(bounds_).IgnoreError();
  ApplyAnchorTable();
}

void ConfigPublisher::ApplyAnchorTable() {
  std::vector<EstimatorAnchor> table;
  for (const AnchorRecord& a : anchors_) {
    const GatewayDevice* d = AnchorBoard(a);
    if (d == nullptr) continue;
    table.push_back(EstimatorAnchor{*d->record.short_address, *a.fields.device_id,
                                    Vector3(a.fields.x_m, a.fields.y_m, a.fields.z_m), 0});
  }
  tracking_.SetAnchors(table);
}

bool ConfigPublisher::BuildConfig(const SiteSettings& site, Candidate* out) const {
  std::vector<ConfigAnchor> anchors;
  for (const AnchorRecord& a : anchors_) {
    const GatewayDevice* d = AnchorBoard(a);
    if (d == nullptr) continue;
    anchors.push_back(ConfigAnchor{*d->record.short_address, a.fields.x_m, a.fields.y_m, a.fields.z_m,
                                   a.fields.antenna_delay_ticks, 0});
  }
  const uint32_t tags = registry_.approved_tags();
  out->config = BuildSiteConfig(site, anchors, tags, bounds_, &out->plan, &out->frame);
  if (calibration_) {
    v1::ConfigPush with = out->config;
    SchedulerFrame frame = out->frame;
    CalibrationPlanRequest request = *calibration_;
    request.tags = tags;
    auto info = AddCalibrationPlan(request, &with, &frame);
    if (info.ok()) {
      out->config = std::move(with);
      out->frame = frame;
      out->calibration = *info;
    } else {
      out->calibration_problem = info.status().message();
    }
  }
  out->bytes = out->config.SerializeAsString();
  if (revision_ != 0 && out->bytes == site_config_bytes_) return false;
  out->anchors = anchors.size();
  out->tags = tags;
  out->summary = "{\"anchors\":" + std::to_string(anchors.size()) + ",\"tags\":" + std::to_string(tags) +
                 ",\"bounds_vertices\":" + std::to_string(bounds_.vertex_count) +
                 ",\"slot_length_us\":" + std::to_string(out->plan.slot_length_us) +
                 ",\"superframe_period_us\":" + std::to_string(out->config.schedule().superframe_period_us()) +
                 (out->calibration ? ",\"calibration_run\":" + std::to_string(out->config.calibration().run_id()) : "") +
                 "}";
  return true;
}

void ConfigPublisher::AdoptRevision(int64_t revision, Candidate&& c, const Now& now) {
  revision_ = revision;
  site_config_ = std::move(c.config);
  site_config_bytes_ = std::move(c.bytes);
  frame_ = c.frame;
  calibration_info_ = c.calibration;
  if (calibration_ && !c.calibration) {
    calibration_problem_ = c.calibration_problem;
    spdlog::warn("config revision {}: calibration plan dropped: {}", revision, calibration_problem_);
    calibration_.reset();
  }
  revision_metric_->Set(double(revision_));
  ConfigureScheduler(now);
  if (calibration_info_ && site_.scheduling.per_tag) {
    spdlog::info("config revision {}: calibration run {} under per-tag scheduling: tags keep {} of {} slots per "
                 "superframe of {} us (was {} us), calibration slots from {} us",
                 revision, site_config_.calibration().run_id(), calibration_info_->tag_slots,
                 calibration_info_->tag_slots_normal, calibration_info_->superframe_period_us,
                 calibration_info_->original_superframe_us, calibration_info_->first_slot_start_us);
  }
  spdlog::info("config revision {}: {} anchors, {} tags, slot {} us, superframe {} us", revision_, c.anchors, c.tags,
               c.plan.slot_length_us, c.plan.superframe_period_us);
  EnsurePushes(now);
}

void ConfigPublisher::SetCalibration(std::optional<CalibrationPlanRequest> plan, PlanDone done) {
  if (plan) {
    Candidate c;
    auto previous = calibration_;
    calibration_ = plan;
    BuildConfig(site_, &c);
    calibration_ = previous;
    if (!c.calibration) return done(Status(StatusCode::kInvalidArgument, c.calibration_problem));
    // The board's push (the site's plus the widest revision and slot) must split into parts that
    // each fit one datagram (config_parts.h).
    if (const auto parts = SplitConfigPush(ForDevice(c.config, 0xFFFFFFFFu, 0xFFFFFFFFu)); !parts.ok()) {
      return done(Status(StatusCode::kInvalidArgument, std::string("calibration: ") + parts.status().message()));
    }
  }
  const std::string reason = plan ? "calibration run " + std::to_string(plan->run_id) + " starts"
                                  : "calibration run " + std::to_string(calibration_ ? calibration_->run_id : 0) + " ends";
  calibration_ = std::move(plan);
  calibration_problem_.clear();
  RebuildConfig(
      [this, done = std::move(done)](Result<ControlReply> r) {
        if (!r.ok()) return done(r.status());
        if (calibration_ && !calibration_info_) return done(Status(StatusCode::kInternal, "calibration plan not adopted"));
        done(calibration_info_.value_or(CalibrationPlanInfo{}));
      },
      reason);
}

void ConfigPublisher::RebuildConfig(Done done, std::string reason) {
  auto c = std::make_shared<Candidate>();
  if (!BuildConfig(site_, c.get())) return done(ControlReply{});
  StoreThen(
      store_,
      [c, reason](Store& s) { return s.CreateConfigRevision(Bytes(c->bytes), c->summary, "uwbd", reason); },
      [this, c, done = std::move(done)](Result<int64_t> rev) {
        if (!rev.ok()) return done(Status(StatusCode::kInternal, "store: " + rev.status().ToString()));
        AdoptRevision(*rev, std::move(*c), clock_.now());
        done(ControlReply{});
      });
}

void ConfigPublisher::ConfigureScheduler(const Now& now) {
  if (!site_.scheduling.per_tag) {
    scheduler_.Disable();
    return;
  }
  RfModel model;
  model.capture = site_.scheduling.capture;
  model.path_loss_exponent = site_.scheduling.path_loss_exponent;
  // A tag ranges only with anchors of its ConfigPush table (docs/protocol.md "Per-tag schedule"):
  // at most kMaxPushAnchors (64) of the survey.
  std::vector<v1::AnchorConfig> anchors(site_config_.anchors().begin(), site_config_.anchors().end());
  scheduler_.Configure(static_cast<uint32_t>(revision_), std::move(anchors), SiteRfOf(walls_, obstacles_, model),
                       frame_, site_.filter.mode == FilterMode::kFixedHeight, now);
}

// ---- pushes ----

void ConfigPublisher::StartPush(GatewayDevice& dev, const Now& now) {
  if (revision_ == 0 || dev.record.state != DeviceState::kApproved || !dev.session) return;
  PushState& st = StateOf(dev.record.device_id);
  if (st.refused_revision == revision_) return;
  st.pushing_revision = revision_;
  SendPush(dev, st);
  st.backoff.Start(now.mono_ns);
  pushing_.insert(dev.record.device_id);
}

// Every part of the revision, one datagram each (config_parts.h): a retransmission resends them
// all, the board keeps the parts it holds and acks once it has every one.
void ConfigPublisher::SendPush(GatewayDevice& dev, const PushState& st) {
  const Result<std::vector<v1::ConfigPush>> parts =
      SplitConfigPush(ForDevice(site_config_, static_cast<uint32_t>(st.pushing_revision), registry_.SlotOf(dev)));
  if (!parts.ok()) {  // BuildSiteConfig keeps at most 64 anchors and a part 0 always fits some: not reached
    spdlog::error("device {:#018x}: config revision {}: {}", dev.record.device_id, st.pushing_revision,
                  parts.status().ToString());
    return;
  }
  for (const v1::ConfigPush& part : *parts) {
    downlink_.Clear();
    *downlink_.add_items()->mutable_config_push() = part;
    if (registry_.SendDownlink(dev, downlink_)) pushes_sent_->Increment();
  }
}

void ConfigPublisher::EnsurePushes(const Now& now) {
  for (const auto& [id, d] : registry_.devices()) {
    if (d.record.state != DeviceState::kApproved) continue;
    if (d.record.acked_revision.value_or(0) >= revision_) continue;
    const PushState& st = StateOf(id);
    if (st.pushing_revision == revision_ && st.backoff.active()) continue;
    StartPush(*registry_.Find(id), now);
  }
}

void ConfigPublisher::Forget(uint64_t id) {
  if (auto it = push_.find(id); it != push_.end()) it->second.backoff.Stop();
  pushing_.erase(id);
}

void ConfigPublisher::Tick(const Now& now) {
  for (auto it = pushing_.begin(); it != pushing_.end();) {
    GatewayDevice* dev = registry_.Find(*it);
    PushState& st = StateOf(*it);
    if (dev == nullptr || !st.backoff.active()) {
      it = pushing_.erase(it);
      continue;
    }
    if (st.backoff.due(now.mono_ns)) {
      SendPush(*dev, st);
      st.backoff.Retried(now.mono_ns);
    }
    ++it;
  }
}

int64_t ConfigPublisher::next_due_ns() const {
  int64_t next = INT64_MAX;
  for (uint64_t id : pushing_) {
    auto it = push_.find(id);
    if (it != push_.end() && it->second.backoff.active()) next = std::min(next, it->second.backoff.next_ns());
  }
  return next;
}

void ConfigPublisher::OnConfigAck(GatewayDevice& dev, const v1::ConfigAck& ack) {
  const int64_t rev = ack.revision();
  const uint64_t id = dev.record.device_id;
  PushState& st = StateOf(id);
  acks_->Increment();
  if (ack.result() == v1::CONFIG_RESULT_APPLIED) {
    if (rev == st.pushing_revision) st.backoff.Stop();
    if (dev.record.role == DeviceRole::kTag) scheduler_.OnConfigApplied(id, static_cast<uint32_t>(rev), clock_.now());
    if (dev.record.acked_revision.value_or(0) >= rev) return;  // repeated ack
    StoreThen(store_, [id, rev](Store& s) { return s.SetAckedRevision(id, rev, ConfigOutcome::kAccepted); },
              [this, id, rev](Result<DeviceRecord> r) {
                if (!r.ok()) {
                  // Not recorded: push the revision again (with backoff), so that the board acks it
                  // again and the write is retried.
                  spdlog::warn("device {:#018x}: recording ack of revision {}: {}; pushing it again", id, rev,
                               r.status().ToString());
                  PushState& again = StateOf(id);
                  if (again.pushing_revision == rev && !again.backoff.active()) {
                    again.backoff.Start(clock_.now().mono_ns);
                    pushing_.insert(id);
                  }
                  return;
                }
                registry_.UpdateRecord(*r);
                StateOf(id).refused_revision = 0;
              });
    return;
  }
  if (st.refused_revision == rev) return;
  const char* what = ack.result() == v1::CONFIG_RESULT_STALE     ? "stale"
                     : ack.result() == v1::CONFIG_RESULT_INVALID ? "invalid"
                                                                 : "unsupported";
  const std::string detail = std::string(what) + (ack.error_detail().empty() ? "" : ": " + ack.error_detail());
  refused_->Increment();
  spdlog::warn("device {:#018x} refused config revision {}: {}", id, rev, detail);
  if (rev == st.pushing_revision) st.backoff.Stop();
  st.refused_revision = rev;
  StoreThen(store_, [id, rev, detail](Store& s) { return s.SetAckedRevision(id, rev, ConfigOutcome::kRefused, detail); },
            [this](Result<DeviceRecord> r) {
              if (r.ok()) registry_.UpdateRecord(*r);
            });
}

void ConfigPublisher::OnHeartbeat(GatewayDevice& dev, const v1::Heartbeat& hb, const Now& now) {
  PushState& st = StateOf(dev.record.device_id);
  st.reported_revision = hb.config_revision();
  if (dev.record.role == DeviceRole::kTag) scheduler_.OnConfigApplied(dev.record.device_id, hb.config_revision(), now);
  // A board that rebooted into an older stored config, or lost the push: push again.
  if (revision_ != 0 && hb.config_revision() < revision_ && st.refused_revision != revision_ &&
      !(st.pushing_revision == revision_ && st.backoff.active())) {
    StartPush(dev, now);
  }
}

void ConfigPublisher::RefreshMetrics() {
  int lagging = 0, refused = 0;
  for (const auto& [id, d] : registry_.devices()) {
    if (d.record.state != DeviceState::kApproved || revision_ == 0) continue;
    const PushState* st = push_state(id);
    if (st != nullptr && st->refused_revision == revision_) ++refused;
    else if (d.record.acked_revision.value_or(0) < revision_) ++lagging;
  }
  lagging_->Set(lagging);
  refused_devices_->Set(refused);
  revision_metric_->Set(double(revision_));
}

}  // namespace uwb
