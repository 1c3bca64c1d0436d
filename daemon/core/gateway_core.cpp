#include "daemon/core/gateway_core.h"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>

#include "core/common/antenna_delay.h"
#include "core/geometry/anchor_limits.h"
#include "daemon/core/calibration_record.h"
#include "daemon/core/tag_calibration_record.h"
#include "daemon/hub/position_hub.h"
#include "daemon/metrics/metrics_registry.h"

namespace uwb {
GatewayCore::GatewayCore(GatewayCoreOptions options, const KeyPair& gateway_key, const Clock& clock,
                         DatagramTransport& transport, StoreExecutor& store, MetricsRegistry& metrics,
                         PositionHub& hub)
    : clock_(clock),
      store_(store),
      drops_(metrics),
      hello_limiter_(options.hello_rate_limit),
      history_(options.history, store),
      tracking_(metrics, hub, history_),
      registry_(options.registry, gateway_key, transport, store, history_, drops_, hello_limiter_, clock,
                metrics, *this),
      scheduler_(options.scheduler,
                 [this](uint64_t tag, const v1::TagSchedule& schedule) {
                   GatewayDevice* dev = registry_.Find(tag);
                   if (dev == nullptr) return;
                   schedule_downlink_.Clear();
                   *schedule_downlink_.add_items()->mutable_tag_schedule() = schedule;
                   registry_.SendDownlink(*dev, schedule_downlink_);
                 },
                 [this](uint64_t tag, double asked_hz) { tracking_.SetAskedRate(tag, asked_hz); }),
      publisher_(options.backoff, registry_, tracking_, scheduler_, store, clock, metrics),
      intake_(options.rate_limit, registry_, drops_, hello_limiter_, metrics),
      chunks_(options.ota, no_images_,
               [this](uint64_t device_id, const v1::OtaChunk& chunk) {
                 GatewayDevice* dev = registry_.Find(device_id);
                 if (dev == nullptr) return false;
                 ota_downlink_.Clear();
                 *ota_downlink_.add_items()->mutable_ota_chunk() = chunk;
                 return registry_.SendDownlink(*dev, ota_downlink_);
               },
               metrics),
      settings_push_(options.backoff,
                     [this](uint64_t device_id, const v1::BoardSettings& settings) {
                       GatewayDevice* dev = registry_.Find(device_id);
                       if (dev == nullptr || !dev->session) return false;
                       settings_downlink_.Clear();
                       *settings_downlink_.add_items()->mutable_board_settings() = settings;
                       return registry_.SendDownlink(*dev, settings_downlink_);
                     },
                     store),
      calibration_events_(hub) {
  schedules_sent_ = &metrics.AddCounter("uwbd_tag_schedules_sent_total",
                                        "TagSchedules sent to tags (per-tag scheduling; retransmissions too).");
  schedule_acks_ = &metrics.AddCounter("uwbd_tag_schedule_acks_total", "TagScheduleAcks APPLIED.");
  schedules_refused_ = &metrics.AddCounter("uwbd_tag_schedules_refused_total",
                                           "TagScheduleAcks STALE or INVALID.");
  starved_tags_ = &metrics.AddGauge("uwbd_tag_schedule_starved_tags",
                                    "Tags the slot plan cannot give their floor rate (the channel is full).");
}

GatewayCore::~GatewayCore() = default;

Status GatewayCore::Load(Store& store, const Now& now) {
  auto devices = store.ListDevices();
  if (!devices.ok()) return devices.status();
  registry_.Load(std::move(devices).value());
  if (Status st = publisher_.Load(store, now); !st.ok()) return st;
  LoadCalibration(store, now);
  LoadTagCalibration(store, now);
  RefreshMetrics();
  return Status::Ok();
}

// ---- events ----

void GatewayCore::OnDatagram(const ReceivedDatagram& d, const Now& now) {
  const IntakeVerdict v = intake_.Take(d, now.mono_ns);
  switch (v.kind) {
    case IntakeVerdict::Kind::kDropped: return;
    case IntakeVerdict::Kind::kHello: return registry_.OnHello(v.header, intake_.uplink().items(0).hello(), d, now);
    case IntakeVerdict::Kind::kUnsessioned: return registry_.OnUnsessioned(v.device, v.header, d, v.why, now);
    case IntakeVerdict::Kind::kUplink:
      if (registry_.Accept(*v.device, d, intake_.uplink(), now)) {
        HandleUplink(*v.device, intake_.uplink(), d.rx_realtime_ns, now);
      }
      return;
  }
}

void GatewayCore::HandleUplink(GatewayDevice& dev, const v1::Uplink& up, int64_t rx_ns, const Now& now) {
  const bool tag = dev.record.role == DeviceRole::kTag;
  bool chunk_request = false;
  for (const v1::UplinkMessage& m : up.items()) {
    switch (m.item_case()) {
      case v1::UplinkMessage::kRangeReport:
        if (!tag) break;
        tracking_.OnRangeReport(dev.record.device_id, m.range_report(), rx_ns);
        if (tag_calibration_ && tag_calibration_->request().tag == dev.record.device_id) {
          tag_calibration_->OnRangeReport(m.range_report(), now.mono_ns);
        }
        if (scheduler_.configured()) {
          scheduler_.OnRangeReport(dev.record.device_id, m.range_report(), now);
          const PositionUpdate& u = tracking_.last_update();
          if (u.tag_device_id == dev.record.device_id) scheduler_.OnServerEstimate(u.tag_device_id, u.server, now);
        }
        break;
      case v1::UplinkMessage::kPositionReport:
        if (!tag) break;
        tracking_.OnPositionReport(dev.record.device_id, m.position_report(), rx_ns);
        scheduler_.OnTagFlags(dev.record.device_id, m.position_report().filter_status(), now);
        break;
      case v1::UplinkMessage::kTagScheduleAck:
        if (tag) scheduler_.OnAck(dev.record.device_id, m.tag_schedule_ack(), now);
        break;
      case v1::UplinkMessage::kBoardSettingsAck:
        settings_push_.OnAck(dev, m.board_settings_ack(), now.mono_ns);
        break;
      case v1::UplinkMessage::kAnchorRangeReport:
        if (!tag && calibration_) calibration_->OnReport(dev.record.device_id, m.anchor_range_report(), now.mono_ns);
        break;
      case v1::UplinkMessage::kConfigAck: publisher_.OnConfigAck(dev, m.config_ack()); break;
      case v1::UplinkMessage::kHeartbeat: publisher_.OnHeartbeat(dev, m.heartbeat(), now); break;
      case v1::UplinkMessage::kCommandAck: registry_.OnCommandAck(dev, m.command_ack()); break;
      case v1::UplinkMessage::kOtaChunkRequest:
        chunks_.OnChunkRequest(dev.record.device_id, m.ota_chunk_request(), now.mono_ns);
        chunk_request = true;
        break;
      case v1::UplinkMessage::kOtaStatus:
        // A board on trial must ack a ConfigPush since its boot to pass its health check.
        if (m.ota_status().state() == v1::OTA_STATE_TRIAL) publisher_.StartPush(dev, now);
        if (ota_status_) ota_status_(dev.record.device_id, m.ota_status(), now);
        break;
      default: break;  // Hello inside a sealed frame: nothing to do
    }
  }
  if (chunk_request) ota_due_ns_ = chunks_.Pump(now.mono_ns);  // the first chunks at once, the rest paced
}

Status GatewayCore::OfferImage(uint64_t device_id, uint32_t image_id) {
  GatewayDevice* dev = registry_.Find(device_id);
  if (dev == nullptr) return Status(StatusCode::kNotFound, "device " + std::to_string(device_id) + ": unknown");
  if (dev->record.state != DeviceState::kApproved) {
    return Status(StatusCode::kFailedPrecondition, "device " + std::to_string(device_id) + ": not approved");
  }
  Result<v1::OtaOffer> offer = chunks_.MakeOffer(image_id);
  if (!offer.ok()) return offer.status();
  ota_downlink_.Clear();
  *ota_downlink_.add_items()->mutable_ota_offer() = std::move(offer).value();
  if (!registry_.SendDownlink(*dev, ota_downlink_)) {
    return Status(StatusCode::kFailedPrecondition, "device " + std::to_string(device_id) + ": no session now");
  }
  return Status::Ok();
}

int64_t GatewayCore::OnTick(const Now& now) {
  history_.OnTick(now);
  ota_due_ns_ = chunks_.Pump(now.mono_ns);
  publisher_.Tick(now);
  scheduler_.Tick(now);
  DriveCalibration(now);
  settings_push_.Tick(now.mono_ns);
  DriveTagCalibration(now);
  calibration_events_.Observe(calibration_.get(), now.mono_ns);
  if (now.mono_ns - last_slow_tick_ns_ >= kSlowTickNs) {
    last_slow_tick_ns_ = now.mono_ns;
    tracking_.Tick(now);
    registry_.Tick(now);
    RefreshMetrics();
  }
  return std::min({history_.next_due_ns(), publisher_.next_due_ns(), scheduler_.next_due_ns(),
                   last_slow_tick_ns_ + kSlowTickNs, ota_due_ns_, settings_push_.next_due_ns(),
                   tag_calibration_ && !tag_calibration_->finished() ? tag_calibration_->end_ns() : INT64_MAX});
}

void GatewayCore::Flush(const Now& now) { history_.OnTick(now, true); }

void GatewayCore::RefreshMetrics() {
  registry_.RefreshMetrics();
  publisher_.RefreshMetrics();
  const TagScheduler::Counters& c = scheduler_.counters();
  const uint64_t sent = c.schedules_sent, acks = c.acks, refused = c.stale + c.invalid;
  // The scheduler's counters only grow (Disable keeps them), so the deltas are never negative.
  schedules_sent_->Increment(sent - reported_.schedules_sent);
  schedule_acks_->Increment(acks - reported_.acks);
  schedules_refused_->Increment(refused - (reported_.stale + reported_.invalid));
  reported_ = c;
  starved_tags_->Set(double(scheduler_.plan().starved.size()));
}

// ---- operator changes ----

void GatewayCore::Control(std::function<void(Done)> op, Done done) {
  control_.Enqueue([this, op = std::move(op), done = std::move(done)](std::function<void()> finished) mutable {
    op([this, done = std::move(done), finished = std::move(finished)](Result<ControlReply> r) {
      if (r.ok() && r->revision == 0) r.value().revision = revision();
      if (done) done(std::move(r));
      finished();
    });
  });
}

void GatewayCore::ApproveDevice(uint64_t id, std::optional<DeviceRole> role, Done done) {
  Control([this, id, role](Done d) { Approve(id, role, std::move(d)); }, std::move(done));
}

void GatewayCore::RejectDevice(uint64_t id, Done done) {
  Control([this, id](Done d) { Reject(id, std::move(d)); }, std::move(done));
}

void GatewayCore::ChangeSurvey(ConfigPublisher::SurveyChange change, Done done) {
  auto shared = std::make_shared<ConfigPublisher::SurveyChange>(std::move(change));
  Control([this, shared](Done d) { publisher_.ChangeSurvey(std::move(*shared), std::move(d)); }, std::move(done));
}

void GatewayCore::UpsertAnchor(const AnchorEdit& edit, Done done) {
  ChangeSurvey([edit](Store& s) { return ApplyAnchorEdit(s, edit); }, std::move(done));
}

void GatewayCore::DeleteAnchor(const std::string& anchor_id, Done done) {
  ChangeSurvey([anchor_id](Store& s) { return s.DeleteAnchor(anchor_id, "api"); }, std::move(done));
}

void GatewayCore::SetSiteSettings(const std::string& json, Done done) {
  Control([this, json](Done d) { publisher_.SetSiteSettings(json, std::move(d)); }, std::move(done));
}

void GatewayCore::SendCommand(uint64_t id, BoardCommand command, uint32_t duration_ms, Done done) {
  Control([this, id, command, duration_ms](Done d) { d(registry_.Command(id, command, duration_ms)); },
          std::move(done));
}

void GatewayCore::Approve(uint64_t id, std::optional<DeviceRole> role, Done done) {
  registry_.Approve(id, role, [this, id, done = std::move(done)](Result<ControlReply> r, bool changed) {
    if (!r.ok() || !changed) return done(std::move(r));
    // A new tag changes the TDMA plan, a new anchor board the anchor list: maybe a new revision.
    publisher_.DevicesChanged([this, id, done](Result<ControlReply> rr) {
      if (rr.ok()) {
        if (GatewayDevice* dev = registry_.Find(id)) {
          publisher_.StartPush(*dev, clock_.now());
          // Approved with the session it opened while pending: online as an approved board now.
          if (dev->session && board_online_) board_online_(id, dev->record.firmware_version);
        }
      }
      done(std::move(rr));
    });
  });
}

void GatewayCore::Reject(uint64_t id, Done done) {
  registry_.Reject(id, [this, id, done = std::move(done)](Result<ControlReply> r) {
    if (!r.ok()) return done(std::move(r));
    publisher_.Forget(id);
    tracking_.Forget(id);
    chunks_.Forget(id);
    scheduler_.Forget(id);
    settings_push_.Forget(id);
    publisher_.DevicesChanged(done);
  });
}

// ---- calibration run ----

void GatewayCore::LoadCalibration(Store& store, const Now& now) {
  // The latest run is served again and can still be accepted. One stored unfinished was cut by
  // the restart: its plan is gone (publisher_.Load rebuilt the config without it), so it failed.
  auto runs = store.ListCalibrationRuns(1);
  if (!runs.ok()) {
    spdlog::warn("calibration runs not loaded: {}", runs.status().message());
    return;
  }
  if (runs->empty()) return;
  const CalibrationRunRecord& rec = runs->front();
  auto run = FromRecord(rec);
  if (!run.ok()) {
    spdlog::warn("{}", run.status().message());
    return;
  }
  calibration_ = std::move(run).value();
  if (rec.state != "done" && rec.state != "failed") {
    spdlog::warn("calibration run {} was {} when uwbd stopped: {}", rec.run_id, rec.state, kRestartedDuringRunMessage);
    if (Status st = store.SaveCalibrationRun(ToRecord(*calibration_, now.mono_ns, now.wall_ms())); !st.ok()) {
      spdlog::warn("calibration run {}: {}", rec.run_id, st.message());
    }
  }
}

void GatewayCore::PersistCalibration(CalibrationRun& run) {
  const Now now = clock_.now();
  OnStore(store_, [rec = ToRecord(run, now.mono_ns, now.wall_ms())](Store& s) {
    if (Status st = s.SaveCalibrationRun(rec); !st.ok()) spdlog::warn("calibration run {}: not stored: {}", rec.run_id, st.message());
  });
}

void GatewayCore::StartCalibration(CalibrationOptions options, Done done) {
  auto opts = std::make_shared<CalibrationOptions>(std::move(options));
  Control(
      [this, opts](Done d) {
        if (calibration_ && !calibration_->finished()) {
          return d(Status(StatusCode::kFailedPrecondition,
                          "calibration run " + std::to_string(calibration_->run_id()) + " is " +
                              CalibrationStateName(calibration_->state())));
        }
        if (opts->rounds < 1 || opts->rounds > 1000) return d(Status(StatusCode::kInvalidArgument, "rounds: outside 1 .. 1000"));
        if (!opts->delays && !opts->self_survey) {
          return d(Status(StatusCode::kInvalidArgument, "nothing to solve: ask for delays and/or self_survey"));
        }
        for (const std::string& id : opts->anchors) {
          bool known = false;
          for (const AnchorRecord& a : publisher_.survey()) known |= a.fields.id == id;
          if (!known) return d(Status(StatusCode::kInvalidArgument, "anchor " + id + ": not in the survey"));
        }
        // The run's anchors: the config's (surveyed, with an approved board), in push order.
        std::vector<RunAnchor> anchors;
        CalibrationPlanRequest req;
        req.rounds = opts->rounds;
        for (const v1::AnchorConfig& c : publisher_.site_config().anchors()) {
          for (const AnchorRecord& a : publisher_.survey()) {
            if (!a.fields.device_id) continue;
            const GatewayDevice* dev = registry_.Find(*a.fields.device_id);
            if (dev == nullptr || dev->record.short_address.value_or(0) != c.id()) continue;
            RunAnchor r;
            r.anchor_id = a.fields.id;
            r.device_id = *a.fields.device_id;
            r.short_address = uint16_t(c.id());
            r.position_m = Eigen::Vector3d(a.fields.x_m, a.fields.y_m, a.fields.z_m);
            r.antenna_delay_ticks = a.fields.antenna_delay_ticks;
            r.initiator = opts->anchors.empty() ||
                          std::find(opts->anchors.begin(), opts->anchors.end(), a.fields.id) != opts->anchors.end();
            if (r.initiator && !opts->anchors.empty()) req.initiators.push_back(r.short_address);
            anchors.push_back(r);
          }
        }
        for (const std::string& id : opts->anchors) {
          if (std::none_of(anchors.begin(), anchors.end(), [&](const RunAnchor& r) { return r.anchor_id == id; })) {
            return d(Status(StatusCode::kInvalidArgument,
                            "anchor " + id + ": no approved board in the config (bind a board to it first)"));
          }
        }
        if (anchors.size() < 3) {
          return d(Status(StatusCode::kInvalidArgument,
                          "calibration needs at least 3 surveyed anchors with approved boards, the config has " +
                              std::to_string(anchors.size())));
        }
        if (next_run_id_ == 0) {
          next_run_id_ = uint32_t((clock_.now().wall_ns / 1'000'000'000) & 0x7FFFFFFF) | 1;
          // Ids stay unique across restarts (the store keys runs by id) even if the clock went back.
          if (calibration_ && next_run_id_ <= calibration_->run_id()) next_run_id_ = calibration_->run_id() + 1;
        }
        const uint32_t id = next_run_id_++;
        req.run_id = id;
        auto run = std::make_unique<CalibrationRun>(id, *opts, std::move(anchors), clock_.now().mono_ns);
        CalibrationRun* raw = run.get();
        raw->set_started_wall_ms(clock_.now().wall_ms());
        calibration_ = std::move(run);
        publisher_.SetCalibration(req, [this, raw, id, d = std::move(d)](Result<CalibrationPlanInfo> info) {
          if (calibration_.get() != raw) return d(Status(StatusCode::kFailedPrecondition, "calibration run replaced"));
          if (!info.ok()) {
            raw->Fail(info.status().message());
            PersistCalibration(*raw);
            return d(info.status());
          }
          raw->Pushed(publisher_.revision(), *info, clock_.now().mono_ns);
          PersistCalibration(*raw);
          spdlog::info("calibration run {}: revision {}, {} initiators, slot {} us, superframe {} us, {} slots each ({:.1f} s)",
                       id, publisher_.revision(), info->initiators, info->slot_length_us, info->superframe_period_us,
                       info->slots_per_initiator, info->ranging_s);
          ControlReply r;
          r.calibration_run = id;
          d(r);
        });
      },
      std::move(done));
}

void GatewayCore::DriveCalibration(const Now& now) {
  CalibrationRun* run = calibration_.get();
  if (run == nullptr) return;
  const CalibrationState st = run->state();
  if (st != CalibrationState::kPushing && st != CalibrationState::kCollecting) return;
  if (!publisher_.calibration_info()) {
    run->Solving();
    const std::string why = "the calibration plan was dropped from the config: " + publisher_.calibration_problem();
    Control([this, run, why](Done d) {
      publisher_.SetCalibration(std::nullopt, [this, run, why, d = std::move(d)](Result<CalibrationPlanInfo>) {
        run->Fail(why);
        if (calibration_.get() == run) PersistCalibration(*run);
        d(ControlReply{});
      });
    }, nullptr);
    return;
  }
  if (st == CalibrationState::kPushing) {
    bool all = true;
    for (const RunAnchor& a : run->anchors()) {
      const GatewayDevice* dev = registry_.Find(a.device_id);
      all &= dev != nullptr && dev->record.acked_revision.value_or(0) >= run->Progress(now.mono_ns).config_revision;
    }
    if (all) run->Collecting();
  }
  if (run->RangingDone() || run->TimedOut(now.mono_ns)) EndCalibration();
}

void GatewayCore::EndCalibration() {
  CalibrationRun* run = calibration_.get();
  run->Solving();
  Control([this, run](Done d) {
    publisher_.SetCalibration(std::nullopt, [this, run, d = std::move(d)](Result<CalibrationPlanInfo> r) {
      if (calibration_.get() != run) return d(ControlReply{});
      if (!r.ok()) {
        run->Fail(std::string("restoring the normal schedule: ") + r.status().message());
        PersistCalibration(*run);
        return d(ControlReply{});
      }
      run->Solve();
      PersistCalibration(*run);
      const CalibrationProgress p = run->result().progress;
      spdlog::info("calibration run {}: {} ({} pairs of {}, {} samples, ranging {:.2f} s): {}", run->run_id(),
                   CalibrationStateName(run->state()), p.pairs_heard, p.pairs_expected, p.samples, p.ranging_s,
                   p.message);
      d(ControlReply{});
    });
  }, nullptr);
}

Status GatewayCore::CheckSurveyUnchanged(const CalibrationRun& run,
                                         const std::vector<const CalibrationAnchorResult*>& chosen) const {
  // The proposals are relative to the survey the run started from (delay: that register + d / 2;
  // positions: aligned on those positions), and bound to the board that ranged. An anchor whose
  // board or values changed since (an edit, an import, an earlier accept of another run) is refused:
  // accepting would write a value computed for another survey. Its own proposal already written
  // (this run accepted it before) counts as unchanged.
  const std::string run_name = "calibration run " + std::to_string(run.run_id());
  for (const CalibrationAnchorResult* r : chosen) {
    const RunAnchor& was = r->current;
    const AnchorRecord* now = nullptr;
    for (const AnchorRecord& a : publisher_.survey())
      if (a.fields.id == was.anchor_id) now = &a;
    const std::string name = "anchor " + was.anchor_id;
    if (now == nullptr) {
      return Status(StatusCode::kFailedPrecondition, name + ": removed from the survey since " + run_name +
                                                         "; nothing accepted (start a new run)");
    }
    if (now->fields.device_id.value_or(0) != was.device_id) {
      return Status(StatusCode::kFailedPrecondition,
                    name + ": its board changed since " + run_name + " (was " + calibration::BoardName(was.device_id) +
                        ", now " + (now->fields.device_id ? calibration::BoardName(*now->fields.device_id) : std::string("none")) +
                        "); nothing accepted (start a new run)");
    }
    const bool delays = run.options().delays, positions = run.options().self_survey;
    const uint16_t delay = now->fields.antenna_delay_ticks;
    const Eigen::Vector3d p(now->fields.x_m, now->fields.y_m, now->fields.z_m);
    const bool delay_same = delay == was.antenna_delay_ticks || (delays && delay == r->proposed_delay_ticks);
    const bool position_same = (p - was.position_m).norm() < 1e-6 || (positions && (p - r->proposed_position_m).norm() < 1e-6);
    if (!delay_same || !position_same) {
      char buf[256];
      std::snprintf(buf, sizeof buf, "survey changed since %s (delay %u -> %u ticks, position moved %.3f m)",
                    run_name.c_str(), unsigned(was.antenna_delay_ticks), unsigned(delay), (p - was.position_m).norm());
      return Status(StatusCode::kFailedPrecondition, name + ": " + buf + "; nothing accepted (start a new run)");
    }
  }
  return Status::Ok();
}

void GatewayCore::AcceptCalibration(uint32_t run_id, std::vector<std::string> anchor_ids, std::string who, Done done) {
  Control(
      [this, run_id, ids = std::move(anchor_ids), who = std::move(who)](Done d) {
        CalibrationRun* run = calibration_.get();
        if (run == nullptr || run->run_id() != run_id) {
          return d(Status(StatusCode::kNotFound, "calibration run " + std::to_string(run_id) + ": unknown (not the latest run)"));
        }
        auto chosen = run->ToAccept(ids);
        if (!chosen.ok()) return d(chosen.status());
        if (Status st = CheckSurveyUnchanged(*run, *chosen); !st.ok()) return d(st);
        auto edits = std::make_shared<std::vector<AnchorUpdate>>();
        std::vector<std::string> names;
        for (const CalibrationAnchorResult* r : *chosen) {
          AnchorUpdate e{r->current.anchor_id, {}, std::nullopt};
          if (run->options().delays) e.patch.antenna_delay_ticks = r->proposed_delay_ticks;
          if (run->options().self_survey) {
            e.patch.x_m = r->proposed_position_m.x();
            e.patch.y_m = r->proposed_position_m.y();
            e.patch.z_m = r->proposed_position_m.z();
          }
          const AnchorVerdict v = CheckAnchorValues(AnchorValues{e.patch.x_m.value_or(r->current.position_m.x()),
                                                                 e.patch.y_m.value_or(r->current.position_m.y()),
                                                                 e.patch.z_m.value_or(r->current.position_m.z()),
                                                                 e.patch.antenna_delay_ticks.value_or(r->current.antenna_delay_ticks), 0});
          if (!v.ok()) return d(Status(StatusCode::kInvalidArgument, "anchor " + e.id + ": " + v.status.message()));
          names.push_back(e.id);
          edits->push_back(std::move(e));
        }
        const std::string by = who + " (calibration run " + std::to_string(run_id) + ")";
        // One store transaction for every chosen anchor: a failure part way changes nothing, and
        // one config revision carries the accept.
        publisher_.ChangeSurvey(
            [edits, by](Store& s) -> Status {
              auto r = s.UpdateAnchors(*edits, by);
              return r.ok() ? Status::Ok() : r.status();
            },
            [this, run, names, d = std::move(d)](Result<ControlReply> r) {
              if (r.ok() && calibration_.get() == run) {
                run->MarkAccepted(names, publisher_.revision());
                PersistCalibration(*run);
              }
              d(std::move(r));
            });
      },
      std::move(done));
}

// ---- tag calibration ----

void GatewayCore::StartTagCalibration(TagCalibrationRequest request, Done done) {
  auto req = std::make_shared<TagCalibrationRequest>(std::move(request));
  Control(
      [this, req](Done d) {
        if (tag_calibration_ && !tag_calibration_->finished()) {
          return d(Status(StatusCode::kFailedPrecondition,
                          "tag calibration " + std::to_string(tag_calibration_->id()) + " is still collecting"));
        }
        const std::string tag = "device " + calibration::BoardName(req->tag).substr(6);
        const GatewayDevice* dev = registry_.Find(req->tag);
        if (dev == nullptr) return d(Status(StatusCode::kNotFound, tag + ": unknown"));
        if (dev->record.state != DeviceState::kApproved) return d(Status(StatusCode::kFailedPrecondition, tag + ": not approved"));
        if (dev->record.role != DeviceRole::kTag) {
          return d(Status(StatusCode::kInvalidArgument, tag + ": not a tag (anchors are calibrated by a calibration run)"));
        }
        for (int k = 0; k < 3; ++k) {
          if (!std::isfinite(req->point_m[k]) || std::fabs(req->point_m[k]) > 10000) {
            return d(Status(StatusCode::kInvalidArgument, std::string("point.") + "xyz"[k] + "_m: must be finite, |value| <= 10000 m"));
          }
        }
        if (!(req->duration_s > 0 && req->duration_s <= 300)) {
          return d(Status(StatusCode::kInvalidArgument, "duration_s: outside (0, 300]"));
        }
        std::vector<TagCalibrationAnchor> anchors;
        for (const v1::AnchorConfig& c : publisher_.site_config().anchors()) {
          for (const AnchorRecord& a : publisher_.survey()) {
            if (!a.fields.device_id) continue;
            const GatewayDevice* ad = registry_.Find(*a.fields.device_id);
            if (ad == nullptr || ad->record.short_address.value_or(0) != c.id()) continue;
            anchors.push_back({a.fields.id, *a.fields.device_id, uint16_t(c.id()),
                               Eigen::Vector3d(a.fields.x_m, a.fields.y_m, a.fields.z_m)});
          }
        }
        if (anchors.size() < 3) {
          return d(Status(StatusCode::kFailedPrecondition,
                          "tag calibration needs at least 3 surveyed anchors with approved boards in the config, it has " +
                              std::to_string(anchors.size())));
        }
        if (next_tag_calibration_id_ == 0) {
          next_tag_calibration_id_ = uint32_t((clock_.now().wall_ns / 1'000'000'000) & 0x7FFFFFFF) | 1;
        }
        const uint32_t id = next_tag_calibration_id_++;
        const uint16_t current = dev->record.antenna_delay_ticks.value_or(0) == 0 ? kDefaultAntennaDelayTicks : *dev->record.antenna_delay_ticks;
        tag_calibration_ = std::make_unique<TagCalibration>(id, *req, current, std::move(anchors), clock_.now().mono_ns);
        tag_calibration_->set_started_at_ms(clock_.now().wall_ms());
        PersistTagCalibration(*tag_calibration_);
        spdlog::info("tag calibration {}: {} at ({:.3f}, {:.3f}, {:.3f}) m for {:.1f} s, {} anchors, register {}", id, tag,
                     req->point_m.x(), req->point_m.y(), req->point_m.z(), req->duration_s,
                     tag_calibration_->anchors().size(), current);
        ControlReply r;
        r.tag_calibration = id;
        d(r);
      },
      std::move(done));
}

void GatewayCore::DriveTagCalibration(const Now& now) {
  TagCalibration* t = tag_calibration_.get();
  if (t == nullptr || !t->Due(now.mono_ns)) return;
  t->Solve();
  t->set_finished_at_ms(now.wall_ms());
  spdlog::info("tag calibration {}: {}: {}", t->id(), TagCalibrationStateName(t->state()), t->message());
  PersistTagCalibration(*t);
}

void GatewayCore::LoadTagCalibration(Store& store, const Now& now) {
  auto recs = store.ListTagCalibrations(1);
  if (!recs.ok()) {
    spdlog::warn("tag calibrations not loaded: {}", recs.status().message());
    return;
  }
  if (recs->empty()) return;
  const TagCalibrationRecord& rec = recs->front();
  auto t = FromRecord(rec);
  if (!t.ok()) {
    spdlog::warn("{}", t.status().message());
    return;
  }
  tag_calibration_ = std::move(t).value();
  // New ids after the loaded one (they start from the wall clock, which may not have moved on).
  next_tag_calibration_id_ = std::max(next_tag_calibration_id_, rec.calibration_id + 1);
  if (rec.state == "collecting") {
    spdlog::warn("tag calibration {} was collecting when uwbd stopped: {}", rec.calibration_id,
                 kRestartedDuringTagCalibration);
    tag_calibration_->set_finished_at_ms(now.wall_ms());
    if (Status st = store.SaveTagCalibration(ToRecord(*tag_calibration_, now.mono_ns)); !st.ok()) {
      spdlog::warn("tag calibration {}: {}", rec.calibration_id, st.message());
    }
  }
}

void GatewayCore::PersistTagCalibration(const TagCalibration& t) {
  OnStore(store_, [rec = ToRecord(t, clock_.now().mono_ns)](Store& s) {
    if (Status st = s.SaveTagCalibration(rec); !st.ok()) {
      spdlog::warn("tag calibration {}: not stored: {}", rec.calibration_id, st.message());
    }
  });
}

void GatewayCore::AcceptTagCalibration(uint32_t id, bool force, std::string who, Done done) {
  Control(
      [this, id, force, who = std::move(who)](Done d) {
        TagCalibration* t = tag_calibration_.get();
        if (t == nullptr || t->id() != id) {
          return d(Status(StatusCode::kNotFound, "tag calibration " + std::to_string(id) + ": unknown (not the latest)"));
        }
        if (t->state() != TagCalibrationState::kDone) {
          return d(Status(StatusCode::kFailedPrecondition, "tag calibration " + std::to_string(id) + " is " +
                                                               TagCalibrationStateName(t->state()) +
                                                               (t->message().empty() ? "" : ": " + t->message())));
        }
        const calibration::TagDelayResult& r = *t->result();
        if (r.inconsistent && !force) {
          return d(Status(StatusCode::kFailedPrecondition,
                          "tag calibration " + std::to_string(id) + " is flagged (" + r.note +
                              "): check the tag and the point and calibrate again, or accept with force"));
        }
        const uint64_t tag = t->request().tag;
        const uint16_t ticks = r.proposed_register_ticks;
        // The proposal is the register the calibration started from plus its error: refused when
        // the tag's delay changed since (another calibration accepted, an edit), unless it is this
        // proposal already (an accept again).
        const GatewayDevice* dev = registry_.Find(tag);
        if (dev == nullptr) {
          return d(Status(StatusCode::kFailedPrecondition, "tag calibration " + std::to_string(id) + ": the tag " +
                                                               calibration::BoardName(tag) + " is no longer known"));
        }
        const uint16_t now_ticks = dev->record.antenna_delay_ticks.value_or(0) == 0 ? kDefaultAntennaDelayTicks
                                                                                    : *dev->record.antenna_delay_ticks;
        if (now_ticks != t->current_register_ticks() && !(t->accepted() && now_ticks == ticks)) {
          return d(Status(StatusCode::kFailedPrecondition,
                          "tag calibration " + std::to_string(id) + ": the tag's delay changed since it started (" +
                              std::to_string(t->current_register_ticks()) + " -> " + std::to_string(now_ticks) +
                              " ticks); nothing accepted (calibrate again)"));
        }
        char method[128];
        std::snprintf(method, sizeof method, "tag calibration %u at (%.3f, %.3f, %.3f) m%s", id, t->request().point_m.x(),
                      t->request().point_m.y(), t->request().point_m.z(), r.inconsistent ? ", forced" : "");
        StoreThen(
            store_,
            [tag, ticks, who, m = std::string(method)](Store& s) { return s.SetDeviceAntennaDelay(tag, ticks, who, m); },
            [this, t, id, d = std::move(d)](Result<DeviceRecord> rec) {
              if (!rec.ok()) return d(rec.status());
              GatewayDevice* dev = registry_.Find(rec->device_id);
              if (dev != nullptr) {
                dev->record.antenna_delay_ticks = rec->antenna_delay_ticks;
                dev->record.settings_sequence = rec->settings_sequence;
                dev->record.settings_acked_sequence = rec->settings_acked_sequence;
                settings_push_.Sync(dev->record, clock_.now().mono_ns);
              }
              if (tag_calibration_.get() == t) {
                t->MarkAccepted(rec->settings_sequence);
                PersistTagCalibration(*t);
              }
              spdlog::info("tag calibration {} accepted: register {}, BoardSettings {}", id,
                           rec->antenna_delay_ticks.value_or(0), rec->settings_sequence);
              ControlReply reply;
              reply.tag_calibration = id;
              reply.settings_sequence = rec->settings_sequence;
              d(reply);
            });
      },
      std::move(done));
}

// ---- RegistryListener ----

void GatewayCore::OnApprovedSession(GatewayDevice& dev, const Now& now) {
  publisher_.StartPush(dev, now);
  if (dev.record.role == DeviceRole::kTag) scheduler_.OnSession(dev.record.device_id, now);
  settings_push_.Sync(dev.record, now.mono_ns);  // a tag that has not acked its stored settings
  if (board_online_) board_online_(dev.record.device_id, dev.record.firmware_version);
}

void GatewayCore::AutoApprove(uint64_t device_id) {
  Control(
      [this, device_id](Done d) {
        const GatewayDevice* dev = registry_.Find(device_id);
        if (dev == nullptr || dev->record.state != DeviceState::kPending) return d(ControlReply{});
        Approve(device_id, dev->hello_role, [this, device_id, d](Result<ControlReply> r) {
          registry_.AutoApproveDone(device_id, r);
          d(std::move(r));
        });
      },
      nullptr);
}

}  // namespace uwb
