#include "sdk/uwbctl/replay/replay.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <limits>
#include <memory>
#include <string>
#include <unordered_map>
#include <vector>

#include "core/ranging/range_bias.h"
#include "sdk/csv/csv_reader.h"
#include "sdk/csv/csv_writer.h"
#include "sdk/uwbctl/replay/anchors_csv.h"
#include "sdk/uwbctl/replay/positions_csv.h"

namespace uwb {

const char* BadRowName(BadRow kind) {
  switch (kind) {
    case BadRow::kFieldCount: return "field_count";
    case BadRow::kMalformed: return "malformed";
    case BadRow::kNotANumber: return "not_a_number";
    case BadRow::kBadTag: return "bad_tag";
    case BadRow::kUnknownAnchor: return "unknown_anchor";
    case BadRow::kBadRange: return "bad_range";
    case BadRow::kBadPower: return "bad_power";
    case BadRow::kTimeBackwards: return "time_backwards";
  }
  return "unknown";
}

const char* ReplayEstimatorName(ReplayEstimator e) {
  switch (e) {
    case ReplayEstimator::kWindow: return "window";
    case ReplayEstimator::kEkf: return "ekf";
  }
  return "unknown";
}

namespace {

using namespace ranges_csv;  // NOLINT: the schema and its column indices


struct StringHash {
  using is_transparent = void;
  size_t operator()(std::string_view s) const { return std::hash<std::string_view>()(s); }
};

// A row held back by the smoother until its node's smoothed state is known.
struct HeldRow {
  int64_t t_ns = 0;
  size_t tag = 0;
  TrackState causal;
  EpochQuality quality;
};

struct TagContext {
  TagContext(std::string_view tag_id, const AnchorTable* anchors, const FilterSettings& settings, bool window_estimator)
      : id(tag_id), tracker(anchors, settings) {
    if (window_estimator) window = std::make_unique<WindowTracker>(anchors, settings);
  }
  std::string id;
  TagTracker tracker;                      // kEkf
  std::unique_ptr<WindowTracker> window;  // kWindow
  std::vector<RangeObservation> pending;   // kWindow: the epoch being collected
  std::vector<MeasurementStatus> statuses;
  std::vector<SmoothedNode> smoothed;      // smooth: nodes as they left the window, in time order
  bool has_epoch = false;
  int64_t epoch_t_ns = 0;
  EpochQuality quality;  // of the epoch being collected

  bool has_fix() const { return window ? window->has_fix() : tracker.has_fix(); }
  TrackState state() const { return window ? window->state() : tracker.state(); }
  const TrackerCounters& counters() const { return window ? window->counters() : tracker.counters(); }
};

void CollectSmoothed(void* context, const SmoothedNode& node) {
  static_cast<TagContext*>(context)->smoothed.push_back(node);
}

// The smoothed state of `row`: its node (the latest at or before it) extrapolated to its time.
TrackState SmoothedState(const TagContext& tag, const HeldRow& row) {
  const auto it = std::upper_bound(tag.smoothed.begin(), tag.smoothed.end(), row.t_ns,
                                   [](int64_t t, const SmoothedNode& n) { return t < n.t_ns; });
  TrackState s = row.causal;
  if (it == tag.smoothed.begin()) return s;
  const SmoothedNode& n = *(it - 1);
  const double dt = double(row.t_ns - n.t_ns) * 1e-9;
  for (int i = 0; i < n.dimensions; ++i) {
    s.position(i) = Scalar(n.x(i) + n.x(3 + i) * dt);
    s.velocity(i) = Scalar(n.x(3 + i));
  }
  return s;
}

class Engine {
 public:
  Engine(const ReplayOptions& options, ReplayResult* result) : options_(options), result_(result) {}

  void Run();

 private:
  bool Fail(ReplayOutcome outcome, std::string message) {
    result_->outcome = outcome;
    result_->error = std::move(message);
    return false;
  }
  // Handles a bad row: counts it when skipping, else stops. Returns true to go on.
  bool BadRowSeen(BadRow kind, const CsvError& error);
  bool ProcessRow();
  TagContext* FindOrAddTag(std::string_view id);
  void FinishEpoch(TagContext& tag);
  void WriteHeader();
  void WriteSmoothed();

  const ReplayOptions& options_;
  ReplayResult* result_;
  FilterSettings settings_;
  bool power_bias_ = false;
  AnchorSet anchors_;
  CsvReader ranges_;
  CsvWriter out_;
  std::vector<std::unique_ptr<TagContext>> tags_;
  std::unordered_map<std::string, size_t, StringHash, std::equal_to<>> tag_index_;
  TagContext* last_tag_ = nullptr;
  bool window_ = false;
  std::vector<HeldRow> held_;  // smooth: every row, written at the end
};

bool Engine::BadRowSeen(BadRow kind, const CsvError& error) {
  ReplayStats& s = result_->stats;
  const size_t k = static_cast<size_t>(kind);
  if (!options_.skip_bad) return Fail(ReplayOutcome::kInputError, error.ToString());
  if (s.bad_rows[k]++ == 0) s.first_bad_row[k] = error.ToString();
  ++s.bad_rows_total;
  return true;
}

TagContext* Engine::FindOrAddTag(std::string_view id) {
  if (last_tag_ != nullptr && last_tag_->id == id) return last_tag_;
  auto it = tag_index_.find(id);
  if (it != tag_index_.end()) return last_tag_ = tags_[it->second].get();
  tags_.push_back(std::make_unique<TagContext>(id, &anchors_.table, settings_, window_));
  // Ignored: Run() validated the bounds, the only way SetBounds fails.
  tags_.back()->tracker.SetBounds(options_.bounds).IgnoreError();
  if (tags_.back()->window) tags_.back()->window->SetBounds(options_.bounds).IgnoreError();
  if (options_.smooth) tags_.back()->window->SetSmoothSink(&CollectSmoothed, tags_.back().get());
  tag_index_.emplace(std::string(id), tags_.size() - 1);
  return last_tag_ = tags_.back().get();
}

void Engine::WriteHeader() { WritePositionsHeader(out_); }

void Engine::WriteSmoothed() {
  for (auto& t : tags_) t->window->FlushSmoothed();
  std::stable_sort(held_.begin(), held_.end(), [](const HeldRow& a, const HeldRow& b) { return a.t_ns < b.t_ns; });
  for (const HeldRow& row : held_) {
    const TagContext& tag = *tags_[row.tag];
    WritePositionRow(out_, row.t_ns, tag.id, SmoothedState(tag, row), row.quality);
  }
  held_.clear();
}

void Engine::FinishEpoch(TagContext& tag) {
  ++result_->stats.epochs;
  if (tag.window) {
    tag.statuses.resize(tag.pending.size());
    tag.window->UpdateBatch(tag.pending.data(), tag.pending.size(), tag.statuses.data());
    for (const MeasurementStatus& ms : tag.statuses) tag.quality.Add(ms);
    tag.pending.clear();
  }
  if (tag.has_fix()) {
    if (options_.smooth) {
      held_.push_back(HeldRow{tag.epoch_t_ns, tag_index_.find(tag.id)->second, tag.state(), tag.quality});
    } else {
      WritePositionRow(out_, tag.epoch_t_ns, tag.id, tag.state(), tag.quality);
    }
    ++result_->stats.fixes;
  }
  tag.quality = EpochQuality();
  tag.has_epoch = false;
}

bool Engine::ProcessRow() {
  CsvReader& r = ranges_;
  int64_t t_ns = 0;
  double range_m = 0;
  if (!r.GetInt64(kT, &t_ns)) return BadRowSeen(BadRow::kNotANumber, r.error());
  const std::string_view tag_id = r.Field(kTag);
  if (tag_id.empty() || tag_id.size() > kMaxTagIdLength) {
    return BadRowSeen(BadRow::kBadTag,
                      r.Fail(kTag, tag_id.empty() ? std::string("empty tag id")
                                                  : "tag id longer than " + std::to_string(kMaxTagIdLength) +
                                                        " characters"));
  }
  const uint16_t anchor = anchors_.Find(r.Field(kAnchor));
  if (anchor == kNoAnchor) {
    return BadRowSeen(BadRow::kUnknownAnchor,
                      r.Fail(kAnchor, "unknown anchor '" + std::string(r.Field(kAnchor)) + "'"));
  }
  if (!r.GetDouble(kRange, &range_m)) {
    return BadRowSeen(r.error().kind == CsvErrorKind::kOutOfRange ? BadRow::kBadRange : BadRow::kNotANumber,
                      r.error());
  }
  if (range_m < kReplayMinRangeM || range_m > kReplayMaxRangeM) {
    return BadRowSeen(BadRow::kBadRange, r.Fail(kRange, "range " + std::string(r.Field(kRange)) +
                                                            " m outside [-0.5, 1000] m"));
  }
  double rx = 0, fp = 0;
  bool has_rx = false, has_fp = false;
  if (!r.GetOptionalDouble(kRx, &rx, &has_rx) || !r.GetOptionalDouble(kFp, &fp, &has_fp)) {
    return BadRowSeen(r.error().kind == CsvErrorKind::kOutOfRange ? BadRow::kBadPower : BadRow::kNotANumber,
                      r.error());
  }
  if (has_rx && (rx < kReplayMinPowerDbm || rx > kReplayMaxPowerDbm)) {
    return BadRowSeen(BadRow::kBadPower, r.Fail(kRx, "power " + std::string(r.Field(kRx)) +
                                                         " dBm outside [-200, 30] dBm"));
  }
  if (has_fp && (fp < kReplayMinPowerDbm || fp > kReplayMaxPowerDbm)) {
    return BadRowSeen(BadRow::kBadPower, r.Fail(kFp, "power " + std::string(r.Field(kFp)) +
                                                         " dBm outside [-200, 30] dBm"));
  }

  TagContext* tag = FindOrAddTag(tag_id);
  if (tag->has_epoch && t_ns < tag->epoch_t_ns) {
    return BadRowSeen(BadRow::kTimeBackwards,
                      r.Fail(kT, "time goes backwards for tag '" + tag->id + "' (" + std::to_string(t_ns) +
                                     " < " + std::to_string(tag->epoch_t_ns) + ")"));
  }
  if (tag->has_epoch && t_ns > tag->epoch_t_ns) FinishEpoch(*tag);
  tag->has_epoch = true;
  tag->epoch_t_ns = t_ns;

  if (power_bias_ && has_rx) range_m = CorrectRangeForPower(range_m, rx);
  RangeObservation obs;
  obs.t_ns = t_ns;
  obs.anchor_index = anchor;
  obs.range_m = Scalar(range_m);
  if (has_rx && has_fp) obs.rx_minus_fp_db = Scalar(rx - fp);
  ++result_->stats.rows_used;
  if (tag->window) {
    tag->pending.push_back(obs);  // solved as one batch when the epoch completes
    return true;
  }
  const MeasurementStatus ms = tag->tracker.Update(obs);
  tag->quality.Add(ms);
  return true;
}

void Engine::Run() {
  using Clock = std::chrono::steady_clock;
  const auto start = Clock::now();
  ReplayStats& stats = result_->stats;

  settings_ = options_.filter.settings;
  power_bias_ = options_.filter.power_bias_correction;
  if (options_.fixed_height_m) {
    settings_.mode = FilterMode::kFixedHeight;
    settings_.fixed_height_m = Scalar(*options_.fixed_height_m);
  }
  if (const Status st = settings_.Validate(); !st.ok()) {
    Fail(ReplayOutcome::kInputError, std::string("invalid filter settings: ") + st.message());
    return;
  }
  if (const Status st = options_.bounds.Validate(); !st.ok()) {
    Fail(ReplayOutcome::kInputError, std::string("invalid site bounds: ") + st.message());
    return;
  }
  window_ = options_.estimator == ReplayEstimator::kWindow;
  if (options_.smooth && !window_) {
    Fail(ReplayOutcome::kInputError, "smoothing needs the window estimator (--estimator window)");
    return;
  }

  CsvError error;
  if (!LoadAnchorsCsv(options_.anchors_path, &anchors_, &error)) {
    Fail(ReplayOutcome::kInputError, error.ToString());
    return;
  }
  if (!ranges_.Open(options_.ranges_path, kRangesSchema)) {
    Fail(ReplayOutcome::kInputError, ranges_.error().ToString());
    return;
  }
  if (!out_.Open(options_.out_path)) {
    Fail(ReplayOutcome::kOutputError, out_.error().ToString());
    return;
  }
  WriteHeader();

  auto last_progress = start;
  for (;;) {
    const bool row = ranges_.Next();
    if (!row && !ranges_.has_error()) break;
    ++stats.rows;
    if (!row) {
      const BadRow kind =
          ranges_.error().kind == CsvErrorKind::kFieldCount ? BadRow::kFieldCount : BadRow::kMalformed;
      if (!BadRowSeen(kind, ranges_.error())) break;
    } else if (!ProcessRow()) {
      break;
    }
    if (options_.progress && (stats.rows & 0xFFFF) == 0) {
      const auto now = Clock::now();
      if (std::chrono::duration<double>(now - last_progress).count() >= options_.progress_interval_s) {
        last_progress = now;
        ReplayProgress p;
        p.rows = stats.rows;
        p.bytes_done = ranges_.bytes_consumed();
        p.bytes_total = ranges_.bytes_total();
        p.elapsed_s = std::chrono::duration<double>(now - start).count();
        options_.progress(p);
      }
    }
  }
  if (result_->outcome == ReplayOutcome::kOk) {
    // Close the open epoch of every tag, oldest first, so the tail of the file stays in time order.
    std::vector<TagContext*> open;
    for (auto& t : tags_) {
      if (t->has_epoch) open.push_back(t.get());
    }
    std::stable_sort(open.begin(), open.end(),
                     [](const TagContext* a, const TagContext* b) { return a->epoch_t_ns < b->epoch_t_ns; });
    for (TagContext* t : open) FinishEpoch(*t);
    if (options_.smooth) WriteSmoothed();
  }
  if (!out_.Close() && result_->outcome == ReplayOutcome::kOk) {
    Fail(ReplayOutcome::kOutputError, out_.error().ToString());
  }
  if (result_->outcome != ReplayOutcome::kOk) {
    // A failed run leaves no POSITIONS.csv that could be mistaken for a complete one.
    // Only a regular file we created: never a device such as /dev/stdout or a symlink.
    std::error_code ignored;
    if (std::filesystem::symlink_status(options_.out_path, ignored).type() == std::filesystem::file_type::regular) {
      std::filesystem::remove(options_.out_path, ignored);
    }
  }

  stats.tags = tags_.size();
  for (const auto& t : tags_) {
    const TrackerCounters& c = t->counters();
    TrackerCounters& m = stats.measurements;
    m.fused += c.fused;
    m.buffered += c.buffered;
    m.rejected_gate += c.rejected_gate;
    m.rejected_nlos += c.rejected_nlos;
    m.rejected_implausible += c.rejected_implausible;
    m.rejected_stale += c.rejected_stale;
    m.unknown_anchor += c.unknown_anchor;
    m.acquisitions += c.acquisitions;
    m.downweighted += c.downweighted;
  }
  stats.seconds = std::chrono::duration<double>(Clock::now() - start).count();
}

}  // namespace

ReplayResult RunReplay(const ReplayOptions& options) {
  ReplayResult result;
  auto engine = std::make_unique<Engine>(options, &result);  // holds large buffers; keep off the stack
  engine->Run();
  return result;
}

}  // namespace uwb
