#include "daemon/core/gateway_core.h"

#include <algorithm>
#include <memory>

#include "daemon/hub/position_hub.h"
#include "daemon/metrics/metrics_registry.h"

namespace uwb {
GatewayCore::GatewayCore(GatewayCoreOptions options, const KeyPair& gateway_key, const Clock& clock,
                         DatagramTransport& transport, StoreExecutor& store, MetricsRegistry& metrics,
                         PositionHub& hub)
    : clock_(clock),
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
      intake_(options.rate_limit, registry_, drops_, hello_limiter_, metrics) {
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
  for (const v1::UplinkMessage& m : up.items()) {
    switch (m.item_case()) {
      case v1::UplinkMessage::kRangeReport:
        if (!tag) break;
        tracking_.OnRangeReport(dev.record.device_id, m.range_report(), rx_ns);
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
      case v1::UplinkMessage::kConfigAck: publisher_.OnConfigAck(dev, m.config_ack()); break;
      case v1::UplinkMessage::kHeartbeat: publisher_.OnHeartbeat(dev, m.heartbeat(), now); break;
      case v1::UplinkMessage::kCommandAck: registry_.OnCommandAck(dev, m.command_ack()); break;
      default: break;  // Hello inside a sealed frame, OTA status: nothing to do yet
    }
  }
}

int64_t GatewayCore::OnTick(const Now& now) {
  history_.OnTick(now);
  publisher_.Tick(now);
  scheduler_.Tick(now);
  if (now.mono_ns - last_slow_tick_ns_ >= kSlowTickNs) {
    last_slow_tick_ns_ = now.mono_ns;
    tracking_.Tick(now);
    registry_.Tick(now);
    RefreshMetrics();
  }
  return std::min({history_.next_due_ns(), publisher_.next_due_ns(), scheduler_.next_due_ns(),
                   last_slow_tick_ns_ + kSlowTickNs});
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
        if (GatewayDevice* dev = registry_.Find(id)) publisher_.StartPush(*dev, clock_.now());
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
    scheduler_.Forget(id);
    publisher_.DevicesChanged(done);
  });
}

// ---- RegistryListener ----

void GatewayCore::OnApprovedSession(GatewayDevice& dev, const Now& now) {
  publisher_.StartPush(dev, now);
  if (dev.record.role == DeviceRole::kTag) scheduler_.OnSession(dev.record.device_id, now);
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
