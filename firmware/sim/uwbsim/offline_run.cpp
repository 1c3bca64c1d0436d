#include "firmware/sim/uwbsim/offline_run.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <sstream>

#include "firmware/app/board_observer.h"
#include "sdk/csv/csv_writer.h"
#include "sdk/uwbctl/replay/positions_csv.h"

namespace uwb::sim {
namespace {

// Watches every tag and writes the output files while the simulation runs.
class Recorder final : public BoardObserver {
 public:
  Recorder(World& world, bool files) : world_(world), files_(files) {}

  bool Open(const std::string& dir, std::string* error) {
    namespace fs = std::filesystem;
    std::error_code ec;
    fs::create_directories(dir, ec);
    if (ec) {
      *error = dir + ": " + ec.message();
      return false;
    }
    const std::pair<CsvWriter*, const char*> files[] = {
        {&ranges_, "ranges.csv"}, {&truth_, "truth.csv"}, {&positions_, "positions.csv"}};
    for (const auto& [w, name] : files) {
      if (!w->Open((fs::path(dir) / name).string())) {
        *error = w->error().ToString();
        return false;
      }
    }
    for (const char* h : {"t_ns", "tag", "anchor", "range_m", "rx_dbm", "fp_dbm"}) ranges_.Text(h);
    ranges_.EndRow();
    for (const char* h : {"t_ns", "tag", "x", "y", "z"}) truth_.Text(h);
    truth_.EndRow();
    WritePositionsHeader(positions_);
    return true;
  }

  bool Close(std::string* error) {
    bool ok = true;
    for (CsvWriter* w : {&ranges_, &truth_, &positions_}) {
      if (!w->Close() && ok) {
        *error = w->error().ToString();
        ok = false;
      }
    }
    return ok;
  }

  void OnRound(uint16_t tag, const RoundResult& r, const float* corrected, int64_t t_ns,
               int64_t start_ns, int64_t end_ns) override {
    round_ms_.push_back(double(end_ns - start_ns) * 1e-6);
    if (!r.has_ranges) return;
    ++rounds_;
    const std::string tag_id = HexId(tag);
    const int64_t t_ps = t_ns * 1000;
    const Eigen::Vector3d tag_pos = world_.TruthAt(tag, t_ps).value_or(Eigen::Vector3d::Zero());
    bool lost = false;
    for (size_t i = 0; i < r.count; ++i) {
      const RangeSample& s = r.samples[i];
      if (s.status != SampleStatus::kOk) {
        lost = true;
        continue;
      }
      ++ranges_ok_;
      const auto anchor_pos = world_.TruthAt(s.anchor, t_ps);
      if (anchor_pos) {
        const Link link = world_.medium().propagation().Evaluate(*anchor_pos, tag_pos, s.anchor, tag,
                                                                 world_.scenario().phy.channel);
        if (link.obstacles == 0) {
          const double err = double(corrected[i]) - (tag_pos - *anchor_pos).norm();
          ++los_;
          sum_ += err;
          sum2_ += err * err;
        } else {
          nlos_min_ = nlos_ == 0 ? link.nlos_bias_m : std::min(nlos_min_, link.nlos_bias_m);
          nlos_max_ = nlos_ == 0 ? link.nlos_bias_m : std::max(nlos_max_, link.nlos_bias_m);
          nlos_sum_ += link.nlos_bias_m;
          ++nlos_;
        }
      }
      if (files_) {
        ranges_.Int(t_ns);
        ranges_.Text(tag_id);
        ranges_.Text(HexId(s.anchor));
        ranges_.Fixed(double(corrected[i]), 4);
        Power(s.rx_dbm);
        Power(s.fp_dbm);
        ranges_.EndRow();
      }
    }
    if (lost) ++lost_rounds_;
    if (files_) {
      truth_.Int(t_ns);
      truth_.Text(tag_id);
      truth_.Fixed(tag_pos.x(), 4);
      truth_.Fixed(tag_pos.y(), 4);
      truth_.Fixed(tag_pos.z(), 4);
      truth_.EndRow();
    }
  }

  void OnTrack(uint16_t tag, const TrackState& state, const EpochQuality& q) override {
    ++updates_[tag];
    if (!files_) return;
    WritePositionRow(positions_, state.t_ns, HexId(tag), state, q);
  }

  void Fill(OfflineSummary* s) const {
    std::vector<double> rt = round_ms_;
    std::sort(rt.begin(), rt.end());
    if (!rt.empty()) {
      s->round_time_ms_median = rt[rt.size() / 2];
      s->round_time_ms_p99 = rt[std::min(rt.size() - 1, size_t(std::ceil(0.99 * double(rt.size()))) - 1)];
    }
    s->rounds = rounds_;
    s->lost_rounds = lost_rounds_;
    s->ranges = ranges_ok_;
    s->los_ranges = los_;
    if (los_ > 0) {
      s->range_error_m_mean = sum_ / double(los_);
      const double var = sum2_ / double(los_) - s->range_error_m_mean * s->range_error_m_mean;
      s->range_error_m_std = std::sqrt(std::max(0.0, var));
    }
    s->nlos_ranges = nlos_;
    if (nlos_ > 0) {
      s->nlos_bias_m_min = nlos_min_;
      s->nlos_bias_m_mean = nlos_sum_ / double(nlos_);
      s->nlos_bias_m_max = nlos_max_;
    }
    for (const auto& [tag, n] : updates_) {
      (void)n;
      s->updates_per_s.emplace_back(tag, 0.0);
    }
  }
  const std::map<uint32_t, uint64_t>& updates() const { return updates_; }

 private:
  // A power column: empty when the radio has no diagnostics (NaN), which replay reads as unknown.
  void Power(float dbm) {
    if (std::isfinite(dbm)) {
      ranges_.Fixed(double(dbm), 2);
    } else {
      ranges_.Text("");
    }
  }

  World& world_;
  bool files_;
  CsvWriter ranges_, truth_, positions_;
  std::vector<double> round_ms_;
  std::map<uint32_t, uint64_t> updates_;
  uint64_t rounds_ = 0, lost_rounds_ = 0, ranges_ok_ = 0, los_ = 0, nlos_ = 0;
  double sum_ = 0, sum2_ = 0, nlos_min_ = 0, nlos_max_ = 0, nlos_sum_ = 0;
};

std::string Num(double v) {
  if (!std::isfinite(v)) return "null";
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.6g", v);
  return buf;
}

}  // namespace

std::string HexId(uint32_t id) {
  char buf[16];
  std::snprintf(buf, sizeof buf, "0x%02x", id);
  return buf;
}

bool RunOffline(const Scenario& scenario, const OfflineOptions& options, OfflineSummary* summary,
                std::string* error) {
  const auto wall0 = std::chrono::steady_clock::now();
  SimSite site(scenario, options.site);
  Recorder rec(site.world(), !options.out_dir.empty());
  if (!options.out_dir.empty() && !rec.Open(options.out_dir, error)) return false;
  site.SetObserver(&rec);
  const Status boot = site.Boot();
  if (!boot.ok()) {
    *error = std::string("boot failed: ") + boot.message();
    return false;
  }
  const int64_t end_ps = int64_t(options.duration_s * double(kPsPerS));
  auto last_progress = std::chrono::steady_clock::now();
  for (int64_t t = 0; t < end_ps;) {
    t = std::min(end_ps, t + 100 * kPsPerMs);
    site.world().RunUntil(t);
    const auto now = std::chrono::steady_clock::now();
    if (options.progress && now - last_progress > std::chrono::seconds(1)) {
      options.progress(double(t) / double(kPsPerS), options.duration_s);
      last_progress = now;
    }
  }
  OfflineSummary s;
  s.sim_time_s = options.duration_s;
  rec.Fill(&s);
  s.updates_per_s.clear();
  for (size_t i = 0; i < site.size(); ++i) {
    if (site.platform(i).role != BoardRole::kTag) continue;
    const uint32_t id = site.platform(i).id();
    const auto it = rec.updates().find(id);
    const double ups = it == rec.updates().end() ? 0.0 : double(it->second) / options.duration_s;
    s.updates_per_s.emplace_back(id, ups);
    s.updates_per_s_total += ups;
  }
  s.frames = site.world().counters().frames_sent;
  s.collisions = site.world().counters().collisions;
  s.wall_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  site.SetObserver(nullptr);
  if (!options.out_dir.empty()) {
    if (!rec.Close(error)) return false;
    namespace fs = std::filesystem;
    std::ofstream anchors(fs::path(options.out_dir) / "anchors.csv");
    anchors << "id,x,y,z\n";
    for (size_t i = 0; i < site.size(); ++i) {
      Board& b = site.platform(i);
      if (b.role != BoardRole::kAnchor) continue;
      anchors << HexId(b.id()) << ',' << Num(b.configured_position.x()) << ','
              << Num(b.configured_position.y()) << ',' << Num(b.configured_position.z()) << '\n';
    }
    std::ofstream json(fs::path(options.out_dir) / "summary.json");
    json << SummaryJson(s);
    if (!anchors || !json) {
      *error = options.out_dir + ": cannot write anchors.csv or summary.json";
      return false;
    }
  }
  *summary = s;
  return true;
}

std::string SummaryJson(const OfflineSummary& s) {
  std::ostringstream o;
  o << "{\n";
  o << "  \"sim_time_s\": " << Num(s.sim_time_s) << ",\n";
  o << "  \"round_time_ms\": {\"median\": " << Num(s.round_time_ms_median)
    << ", \"p99\": " << Num(s.round_time_ms_p99) << "},\n";
  o << "  \"updates_per_s\": {\"total\": " << Num(s.updates_per_s_total) << ", \"per_tag\": {";
  for (size_t i = 0; i < s.updates_per_s.size(); ++i) {
    o << (i ? ", " : "") << '"' << HexId(s.updates_per_s[i].first) << "\": "
      << Num(s.updates_per_s[i].second);
  }
  o << "}},\n";
  o << "  \"frames\": " << s.frames << ",\n";
  o << "  \"collisions\": " << s.collisions << ",\n";
  o << "  \"rounds\": " << s.rounds << ",\n";
  o << "  \"lost_rounds\": " << s.lost_rounds << ",\n";
  o << "  \"range_error_m\": {\"mean\": " << Num(s.range_error_m_mean)
    << ", \"std\": " << Num(s.range_error_m_std) << ", \"los_ranges\": " << s.los_ranges << "},\n";
  o << "  \"nlos_bias_m\": {\"min\": " << Num(s.nlos_bias_m_min) << ", \"mean\": " << Num(s.nlos_bias_m_mean)
    << ", \"max\": " << Num(s.nlos_bias_m_max) << ", \"nlos_ranges\": " << s.nlos_ranges << "},\n";
  o << "  \"wall_time_s\": " << Num(s.wall_time_s) << "\n";
  o << "}\n";
  return o.str();
}

}  // namespace uwb::sim
