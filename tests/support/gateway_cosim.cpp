#include "tests/support/gateway_cosim.h"

#include <arpa/inet.h>
#include <netinet/in.h>

#include <algorithm>
#include <cstring>

#include "core/protocol/protocol_init.h"
#include "daemon/core/store_executor.h"
#include "daemon/core/datagram_transport.h"
#include "firmware/sim/uwbsim/offline_run.h"

namespace uwb::testing {
namespace {

constexpr int64_t kMonoOriginNs = 5'000'000'000;
constexpr int64_t kWallOriginNs = 1'780'000'000'000'000'000;

// 10.b.b.b:7000 for board index b.
PeerAddress BoardAddress(size_t board) {
  PeerAddress a;
  sockaddr_in in{};
  in.sin_family = AF_INET;
  in.sin_port = htons(7000);
  in.sin_addr.s_addr = htonl(0x0A000000u | uint32_t(board + 1));
  std::memcpy(&a.addr, &in, sizeof in);
  a.len = sizeof in;
  return a;
}

size_t BoardOf(const PeerAddress& a) {
  sockaddr_in in{};
  std::memcpy(&in, &a.addr, sizeof in);
  return size_t(ntohl(in.sin_addr.s_addr) & 0x00FFFFFFu) - 1;
}

}  // namespace

class GatewayCosim::SimClock final : public Clock {
 public:
  explicit SimClock(const int64_t* sim_ns) : sim_ns_(sim_ns) {}
  Now now() const override { return Now{kMonoOriginNs + *sim_ns_, kWallOriginNs + *sim_ns_}; }

 private:
  const int64_t* sim_ns_;
};

class GatewayCosim::Transport final : public DatagramTransport {
 public:
  explicit Transport(GatewayCosim* owner) : owner_(owner) {}
  bool Send(std::span<const uint8_t> bytes, const PeerAddress& to) override {
    const size_t board = BoardOf(to);
    if (owner_->site_ == nullptr || board >= owner_->site_->size()) return true;  // nobody there
    owner_->down_.push_back({owner_->sim_ns_ + owner_->options_.link_latency_ns, board,
                             std::vector<uint8_t>(bytes.begin(), bytes.end())});
    return true;
  }

 private:
  GatewayCosim* owner_;
};

class GatewayCosim::Executor final : public StoreExecutor {
 public:
  explicit Executor(Store* store) : store_(store) {}
  void Submit(std::unique_ptr<StoreJob> job) override { queue_.push_back(std::move(job)); }
  size_t RunAll() {
    size_t n = 0;
    while (!queue_.empty()) {
      std::unique_ptr<StoreJob> job = std::move(queue_.front());
      queue_.pop_front();
      job->Run(*store_);
      if (job->has_completion()) job->Complete();
      ++n;
    }
    return n;
  }

 private:
  Store* store_;
  std::deque<std::unique_ptr<StoreJob>> queue_;
};

TagHeightRange TagHeightRangeOf(const sim::Scenario& scenario) {
  double lowest_anchor = scenario.size_m.z();
  for (const auto& a : scenario.anchors) lowest_anchor = std::min(lowest_anchor, a.position.z());
  TagHeightRange r;
  r.ceiling = !scenario.anchors.empty() && lowest_anchor > 2.0;
  r.z_max_m = r.ceiling ? lowest_anchor - 1.0 : scenario.size_m.z();
  return r;
}

GatewayCosim::GatewayCosim(const sim::Scenario& scenario, CosimOptions options)
    : scenario_(scenario), options_(std::move(options)), clock_(std::make_unique<SimClock>(&sim_ns_)) {}

GatewayCosim::~GatewayCosim() {
  if (site_ != nullptr) site_->SetObserver(nullptr);
  if (core_ != nullptr) {
    core_->Flush(clock_->now());
    executor_->RunAll();
    core_.reset();
  }
  if (store_ != nullptr) (void)store_->FlushPositions();
}

uint64_t GatewayCosim::DeviceId(size_t board) const { return sim::kDeviceIdBase | site_->platform(board).id(); }

double GatewayCosim::now_s() const { return double(sim_ns_) * 1e-9; }

Status GatewayCosim::Start() {
  if (Status st = ProtocolInit(); !st.ok()) return st;
  if (Status st = GenerateKeyPair(&key_); !st.ok()) return st;
  auto opened = Store::Open(options_.state_dir + "/uwbd.db");
  if (!opened.ok()) return opened.status();
  store_ = std::move(opened).value();

  sim::SiteOptions so;
  so.preconfigured = false;
  so.gateway = true;
  so.calibrated_antenna_delays = options_.calibrated;
  so.gateway_public_key = key_.public_key;
  site_ = std::make_unique<sim::SimSite>(scenario_, so);

  // The survey, as `uwbsim --write-survey` writes it.
  std::vector<SurveyRow> rows;
  for (size_t i = 0; i < site_->size(); ++i) {
    sim::Board& b = site_->platform(i);
    if (b.role != sim::BoardRole::kAnchor) {
      CosimTagTrack t;
      t.tag = static_cast<uint16_t>(b.id());
      tracks_.push_back(std::move(t));
      continue;
    }
    anchors_.emplace_back(b.id(), site_->world().TruthAt(b.id(), 0).value_or(b.configured_position));
    SurveyRow r;
    r.id = sim::HexId(b.id());
    r.x_m = b.configured_position.x();
    r.y_m = b.configured_position.y();
    r.z_m = b.configured_position.z();
    r.antenna_delay_ticks = sim::ConfiguredAnchorDelay(b, options_.calibrated);
    r.device_id = sim::kDeviceIdBase | b.id();
    r.line = int(rows.size()) + 2;
    rows.push_back(r);
  }
  if (auto report = store_->ImportSurvey(rows, SurveyImportMode::kAddMissingOnly, "cosim"); !report.ok())
    return report.status();
  if (options_.site_layout) {
    // The site's radio layout as an installer would enter it: the scenario's walls, and its boxes
    // as obstacle prisms; every anchor on that site.
    SiteFields site;
    site.name = scenario_.name.empty() ? "cosim" : scenario_.name;
    for (const sim::Wall& w : scenario_.walls) {
      SiteWall sw;
      sw.from = Vector2(Scalar(w.a.x()), Scalar(w.a.y()));
      sw.to = Vector2(Scalar(w.b.x()), Scalar(w.b.y()));
      sw.height_m = w.height_m;
      sw.attenuation_db = w.rf.attenuation_db;
      site.walls.push_back(sw);
    }
    for (const sim::Box& b : scenario_.obstacles) {
      SiteObstacle so;
      so.footprint = {Vector2(Scalar(b.min.x()), Scalar(b.min.y())), Vector2(Scalar(b.max.x()), Scalar(b.min.y())),
                      Vector2(Scalar(b.max.x()), Scalar(b.max.y())), Vector2(Scalar(b.min.x()), Scalar(b.max.y()))};
      so.z_min_m = b.min.z();
      so.z_max_m = b.max.z();
      so.attenuation_db = b.rf.attenuation_db;
      site.obstacles.push_back(std::move(so));
    }
    // Where a tag can be, as an installer enters it: the scenario's floor polygon (else its floor
    // box), at the heights of TagHeightRangeOf.
    if (scenario_.floor.size() >= 3 && scenario_.floor.size() <= kMaxBoundsVertices) {
      for (const Eigen::Vector2d& v : scenario_.floor)
        site.bounds.vertices[site.bounds.vertex_count++] = Vector2(Scalar(v.x()), Scalar(v.y()));
    } else {
      site.bounds = SiteBounds::Box(0, 0, Scalar(scenario_.size_m.x()), Scalar(scenario_.size_m.y()));
    }
    const TagHeightRange heights = TagHeightRangeOf(scenario_);
    site.bounds.has_height = true;
    site.bounds.z_min_m = Scalar(heights.z_min_m);
    site.bounds.z_max_m = Scalar(heights.z_max_m);
    auto created = store_->CreateSite(site);
    if (!created.ok()) return created.status();
    for (const SurveyRow& r : rows) {
      AnchorPatch patch;
      patch.site_id = std::optional<int64_t>(created->id);
      if (auto u = store_->UpdateAnchor(r.id, patch, "cosim"); !u.ok()) return u.status();
    }
  }
  if (!options_.site_settings_json.empty()) {
    if (Status st = store_->SetSetting("site", options_.site_settings_json, "cosim"); !st.ok()) return st;
  }

  GatewayCoreOptions co = options_.core;
  co.registry.enroll = EnrollMode::kAuto;
  co.registry.auto_approve_per_minute = 1'000'000;
  co.registry.auto_approve_max_total = 1'000'000;
  co.registry.max_pending_devices = std::max<size_t>(co.registry.max_pending_devices, site_->size() + 16);
  executor_ = std::make_unique<Executor>(store_.get());
  transport_ = std::make_unique<Transport>(this);
  core_ = std::make_unique<GatewayCore>(co, key_, *clock_, *transport_, *executor_, metrics_, hub_);
  if (Status st = core_->Load(*store_, clock_->now()); !st.ok()) return st;

  for (size_t i = 0; i < site_->size(); ++i) {
    site_->platform(i).udp.SetSendHook([this, i](const hal::UdpEndpoint&, std::span<const uint8_t> d) {
      up_.push_back({sim_ns_ + options_.link_latency_ns, i, std::vector<uint8_t>(d.begin(), d.end())});
    });
  }
  site_->SetObserver(this);
  if (Status st = site_->Boot(); !st.ok()) return st;
  next_tick_ns_ = 0;
  return Status::Ok();
}

void GatewayCosim::Pump(int64_t sim_ns) {
  for (int round = 0; round < 100; ++round) {
    bool moved = executor_->RunAll() > 0;
    // Both queues are in send order with one latency, so due times are non-decreasing.
    while (!up_.empty() && up_.front().due_ns <= sim_ns) {
      InFlight d = std::move(up_.front());
      up_.pop_front();
      ReceivedDatagram r;
      r.bytes = std::span<const uint8_t>(d.bytes.data(), d.bytes.size());
      r.from = BoardAddress(d.board);
      r.rx_realtime_ns = clock_->now().wall_ns;
      core_->OnDatagram(r, clock_->now());
      ++uplinks_;
      moved = true;
    }
    while (!down_.empty() && down_.front().due_ns <= sim_ns) {
      InFlight d = std::move(down_.front());
      down_.pop_front();
      site_->platform(d.board).udp.Deliver(std::span<const uint8_t>(d.bytes.data(), d.bytes.size()));
      ++downlinks_;
      moved = true;
    }
    if (!moved) return;
  }
}

void GatewayCosim::RunUntil(double t_s) {
  const int64_t end_ns = int64_t(t_s * 1e9);
  while (sim_ns_ < end_ns) {
    sim_ns_ = std::min(end_ns, sim_ns_ + options_.step_ns);
    site_->world().RunUntil(sim_ns_ * (sim::kPsPerS / 1'000'000'000));
    Pump(sim_ns_);
    const Now now = clock_->now();
    if (now.mono_ns >= next_tick_ns_) {
      next_tick_ns_ = core_->OnTick(now);
      Pump(sim_ns_);
    }
  }
}

CosimTagTrack* GatewayCosim::TrackOf(uint16_t short_address) {
  // Observer callbacks name the tag by the short address the gateway gave it; tracks are by the
  // scenario id (= the simulated board's id, what TruthAt takes).
  for (size_t i = 0; i < site_->size(); ++i) {
    if (site_->firmware(i).short_address() != short_address || site_->platform(i).role != sim::BoardRole::kTag)
      continue;
    for (CosimTagTrack& t : tracks_)
      if (t.tag == site_->platform(i).id()) return &t;
  }
  return nullptr;
}

void GatewayCosim::OnRound(uint16_t tag, const RoundResult& r, const float*, int64_t, int64_t, int64_t) {
  CosimTagTrack* t = TrackOf(tag);
  if (t == nullptr || !r.has_ranges) return;
  ++t->rounds;
  for (size_t i = 0; i < r.count; ++i) {
    if (r.samples[i].status == SampleStatus::kOk)
      ++t->ranges;
    else
      ++t->missing;
  }
}

void GatewayCosim::OnTrack(uint16_t short_address, const TrackState& state, const EpochQuality&) {
  CosimTagTrack* t = TrackOf(short_address);
  if (t == nullptr) return;
  const uint16_t tag = t->tag;
  const int64_t now_ps = site_->world().now_ps();
  // A board's clock is the simulated time (SimClock, no boot offset).
  const int64_t now_ns = now_ps / (sim::kPsPerS / 1'000'000'000);
  const int64_t state_ns = std::min(state.t_ns, now_ns);
  const int64_t state_ps = state_ns * (sim::kPsPerS / 1'000'000'000);
  const auto truth = site_->world().TruthAt(tag, state_ps);
  t->fix_t_ns.push_back(now_ns);
  t->fix_latency_ns.push_back(now_ns - state_ns);
  const Eigen::Vector2d p(double(state.position.x()), double(state.position.y()));
  t->error_2d_m.push_back(truth ? (p - truth->head<2>()).norm() : -1.0);
  int los = 0;
  bool moving = false;
  if (truth) {
    const uint8_t channel = site_->world().scenario().phy.channel;
    for (const auto& [id, pos] : anchors_) {
      if ((pos - *truth).norm() > options_.los_range_m) continue;
      if (site_->world().medium().propagation().Evaluate(pos, *truth, id, tag, channel).obstacles == 0) ++los;
    }
    const int64_t back_ps = sim::kPsPerS / 5;
    if (state_ps > back_ps) {
      const auto before = site_->world().TruthAt(tag, state_ps - back_ps);
      moving = before && (*truth - *before).norm() > 0.05 * 0.2;
    }
  }
  t->los_anchors.push_back(static_cast<uint8_t>(std::min(los, 255)));
  t->moving.push_back(moving ? 1 : 0);
}

}  // namespace uwb::testing
