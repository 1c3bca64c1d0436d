#include "firmware/app/tag_app.h"

#include <cmath>

#include "core/ranging/range_bias.h"
#include "firmware/app/tdma.h"

namespace uwb {

static_assert(kMaxSiteAnchors <= kMaxAnchors, "a tag's tracker holds its whole config table");

uwb_v1_RangeStatus RangeStatusOf(SampleStatus status, bool nlos_suspected) {
  switch (status) {
    case SampleStatus::kOk:
      return nlos_suspected ? uwb_v1_RangeStatus_RANGE_STATUS_NLOS_SUSPECTED : uwb_v1_RangeStatus_RANGE_STATUS_OK;
    case SampleStatus::kTimeout: return uwb_v1_RangeStatus_RANGE_STATUS_TIMEOUT;
    case SampleStatus::kRxError: return uwb_v1_RangeStatus_RANGE_STATUS_RX_ERROR;
    case SampleStatus::kImplausible: return uwb_v1_RangeStatus_RANGE_STATUS_IMPLAUSIBLE;
  }
  return uwb_v1_RangeStatus_RANGE_STATUS_UNSPECIFIED;
}

TagApp::TagApp(hal::Radio* radio, UplinkSink* reports)
    : ranging_(radio), session_(reports), tracker_(&table_, FilterSettings{}) {}

void TagApp::Configure(const BoardConfig& config, uint16_t address, uint16_t pan,
                       uint16_t tx_antenna_delay_ticks) {
  bool anchors_changed = config.anchor_count != table_.size();
  for (size_t i = 0; !anchors_changed && i < config.anchor_count; ++i) {
    const Anchor& a = table_.at(uint16_t(i));
    const AnchorEntry& e = config.anchors[i];
    anchors_changed = a.id != e.id || a.position.x() != Scalar(e.x_m) ||
                      a.position.y() != Scalar(e.y_m) || a.position.z() != Scalar(e.z_m) ||
                      a.range_bias_m != Scalar(e.range_bias_m);
  }
  if (has_tag_schedule_ && tag_schedule_.config_revision != config.revision) has_tag_schedule_ = false;
  config_ = config;
  address_ = address;
  pan_ = pan;
  tx_antd_ = tx_antenna_delay_ticks;
  if (anchors_changed) {
    table_.Clear();
    for (size_t i = 0; i < config.anchor_count; ++i) {
      const AnchorEntry& e = config.anchors[i];
      // Ignored: ConfigFromPush accepted these (unique ids, finite values, at most
      // kMaxSiteAnchors <= kMaxAnchors, asserted above), so Add cannot fail.
      table_.Add(e.id, Vector3(Scalar(e.x_m), Scalar(e.y_m), Scalar(e.z_m)), Scalar(e.range_bias_m))
          .IgnoreError();
    }
    tracker_.Reset();
    heard_ = {};
    selected_count_ = 0;
  }
  // Ignored: ConfigFromPush ran the same FilterSettings::Validate, the only way Configure fails.
  tracker_.Configure(config.filter).IgnoreError();
  // Ignored: ConfigFromPush ran SiteBounds::Validate, the only way SetBounds fails.
  tracker_.SetBounds(config.bounds).IgnoreError();
  SelectAnchors();
}

void TagApp::SetTagSchedule(const TagScheduleConfig& schedule) {
  tag_schedule_ = schedule;
  has_tag_schedule_ = true;
  SelectAnchors();
}

void TagApp::ClearTagSchedule() {
  if (!has_tag_schedule_) return;
  has_tag_schedule_ = false;
  SelectAnchors();
}

void TagApp::SelectAnchors() {
  TagRanging::Settings s = ranging_.settings();
  s.address = address_;
  s.pan = pan_;
  s.tx_antenna_delay_ticks = tx_antd_;
  s.method = config_.method;
  const bool own_set = has_tag_schedule_ && tag_schedule_.anchor_count > 0;
  const size_t n = own_set ? tag_schedule_.anchor_count : config_.anchor_count;
  const size_t max = MaxAnchorsForSlot(config_.method, s.timing, schedule().slot_length_us);
  const size_t m = n < max ? n : max;
  std::array<uint8_t, kMaxSiteAnchors> order{};
  for (size_t i = 0; i < n; ++i) order[i] = own_set ? tag_schedule_.anchors[i] : uint8_t(i);
  if (!own_set && n > m) {
    // The whole table and not all of it fits: all places but one go to the anchors the tag knows
    // are near (with a fix: the nearest to the estimate) or hears (without: the recently heard,
    // strongest first); the others, and always at least one place, rotate through the table in
    // turn (discovery: every anchor is polled now and then). The choice changes only every second
    // round so that the one-to-many piggyback completes.
    const uint32_t round = ranging_.counters().rounds;
    if (round % 2 != 0 && selected_count_ == m) {
      for (size_t i = 0; i < m; ++i) order[i] = selected_[i];
    } else {
      std::array<bool, kMaxSiteAnchors> taken{};
      size_t k = 0;
      if (tracker_.has_fix()) {
        const Vector3 p = tracker_.state().position;
        auto dist2 = [&](uint8_t i) {
          const AnchorEntry& e = config_.anchors[i];
          const double dx = double(e.x_m) - double(p.x()), dy = double(e.y_m) - double(p.y()),
                       dz = double(e.z_m) - double(p.z());
          return dx * dx + dy * dy + dz * dz;
        };
        for (size_t i = 1; i < n; ++i) {  // insertion sort by distance (n <= 24)
          for (size_t j = i; j > 0 && dist2(order[j]) < dist2(order[j - 1]); --j) {
            const uint8_t t = order[j];
            order[j] = order[j - 1];
            order[j - 1] = t;
          }
        }
        for (; k + 1 < m; ++k) taken[order[k]] = true;
      } else {
        for (;;) {  // best recently heard, at most m - 1 so one place keeps exploring
          int best = -1;
          for (size_t i = 0; i < n; ++i) {
            if (taken[i] || heard_[i].last_ok_round == 0 || round - heard_[i].last_ok_round > 20) continue;
            if (best < 0 || heard_[i].rx_dbm > heard_[size_t(best)].rx_dbm) best = int(i);
          }
          if (best < 0 || k + 1 >= m) break;
          taken[size_t(best)] = true;
          order[k++] = uint8_t(best);
        }
      }
      for (size_t tries = 0; k < m && tries < n; ++tries) {
        const size_t i = explore_++ % n;
        if (taken[i]) continue;
        taken[i] = true;
        order[k++] = uint8_t(i);
      }
      for (size_t i = 0; i < m; ++i) selected_[i] = order[i];
      selected_count_ = m;
    }
    // Slot order = ascending config index, so an anchor keeps its slot while it stays selected.
    for (size_t i = 1; i < m; ++i) {
      for (size_t j = i; j > 0 && order[j] < order[j - 1]; --j) {
        const uint8_t t = order[j];
        order[j] = order[j - 1];
        order[j - 1] = t;
      }
    }
  }
  bool same = s.anchor_count == m;
  for (size_t i = 0; i < m; ++i) {
    same = same && s.anchors[i] == config_.anchors[order[i]].id;
    s.anchors[i] = config_.anchors[order[i]].id;
  }
  s.anchor_count = uint8_t(m);
  const TagRanging::Settings& cur = ranging_.settings();
  const bool same_link = cur.address == s.address && cur.pan == s.pan && cur.method == s.method &&
                         cur.tx_antenna_delay_ticks == s.tx_antenna_delay_ticks;
  if (same && same_link) return;  // keep the previous round's timestamps
  // Ignored: called only between rounds (StartRound checks busy(); configs apply when idle) and
  // m <= MaxAnchorsForSlot() <= kMaxPollAnchors, so neither failure of SetAnchors/Configure can
  // happen. Only the anchors changed: the ones kept complete the previous round's ranges.
  if (same_link) {
    ranging_.SetAnchors(std::span<const uint16_t>(s.anchors.data(), s.anchor_count)).IgnoreError();
  } else {
    ranging_.Configure(s).IgnoreError();
  }
}

int64_t TagApp::NextRoundNs(int64_t now_ns) const { return NextSlotStartNs(schedule(), now_ns); }

uint32_t TagApp::StartRound(int64_t now_ns) {
  if (ranging_.busy()) return kNoTimeout;
  SelectAnchors();
  current_start_ns_ = now_ns;
  const uint32_t t = ranging_.StartRound();
  return t;
}

uint32_t TagApp::OnEvent(hal::RadioEvent event, int64_t now_ns) {
  if (!ranging_.busy()) return kNoTimeout;
  const uint32_t t = ranging_.OnEvent(event);
  if (!ranging_.busy()) ProcessResult(now_ns);
  return t;
}

void TagApp::ProcessResult(int64_t now_ns) {
  const RoundResult& r = ranging_.result();
  // The round that just ran has id counters().rounds (TagRanging numbers rounds from 1).
  const uint32_t this_round = ranging_.counters().rounds;
  round_start_ns_[this_round % 4] = current_start_ns_;
  const int64_t ranges_t_ns = r.has_ranges ? round_start_ns_[r.round_id % 4] : current_start_ns_;

  EpochQuality q;
  if (r.has_ranges) {
    ++rounds_with_ranges_;
    for (size_t i = 0; i < r.count; ++i) {
      const RangeSample& s = r.samples[i];
      corrected_[i] = float(s.range_m);
      if (s.status != SampleStatus::kOk) continue;
      corrected_[i] = float(CorrectRangeForPower(s.range_m, double(s.rx_dbm)));
      const int ci = config_.FindAnchor(s.anchor);
      if (ci >= 0) heard_[size_t(ci)] = Heard{this_round, s.rx_dbm};
      RangeObservation obs;
      obs.t_ns = ranges_t_ns;
      obs.anchor_index = table_.Find(s.anchor);
      obs.range_m = Scalar(corrected_[i]);
      obs.rx_minus_fp_db = Scalar(s.rx_dbm - s.fp_dbm);
      const MeasurementStatus st = tracker_.Update(obs);
      statuses_[i] = st;
      q.Add(st);
    }
  }
  if (observer_ != nullptr) {
    observer_->OnRound(address_, r, corrected_.data(), ranges_t_ns, current_start_ns_, now_ns);
    if (r.has_ranges && tracker_.has_fix()) observer_->OnTrack(address_, tracker_.state(), q);
  }
  if (session_ == nullptr || !session_->accepting_reports() || !r.has_ranges) return;

  uwb_v1_UplinkMessage m = uwb_v1_UplinkMessage_init_zero;
  m.which_item = uwb_v1_UplinkMessage_range_report_tag;
  uwb_v1_RangeReport& rr = m.item.range_report;
  rr.round_id = r.round_id;
  rr.board_timestamp_ns = uint64_t(now_ns);
  rr.measurements_count = pb_size_t(r.count);
  for (size_t i = 0; i < r.count; ++i) {
    const RangeSample& s = r.samples[i];
    uwb_v1_RangeMeasurement& o = rr.measurements[i];
    o.anchor_id = s.anchor;
    o.range_m = corrected_[i];
    o.tof_ticks = int64_t(std::lround(s.tof_ticks));
    o.rx_dbm = s.rx_dbm;
    o.fp_dbm = s.fp_dbm;
    o.clock_offset_ppm = s.clock_offset_ppm;
    o.status = RangeStatusOf(s.status, statuses_[i].nlos_suspected);
  }
  // Ignored: without a session (not enrolled yet) a report has nowhere to go; the next round sends anew.
  session_->Queue(m).IgnoreError();
  if (tracker_.has_fix()) {
    const TrackState st = tracker_.state();
    uwb_v1_UplinkMessage pm = uwb_v1_UplinkMessage_init_zero;
    pm.which_item = uwb_v1_UplinkMessage_position_report_tag;
    uwb_v1_PositionReport& p = pm.item.position_report;
    p.timestamp_ns = uint64_t(st.t_ns);
    p.x_m = float(st.position.x());
    p.y_m = float(st.position.y());
    p.z_m = float(st.position.z());
    const Matrix3& P = st.position_covariance;
    p.cov_xx = float(P(0, 0));
    p.cov_xy = float(P(0, 1));
    p.cov_xz = float(P(0, 2));
    p.cov_yy = float(P(1, 1));
    p.cov_yz = float(P(1, 2));
    p.cov_zz = float(P(2, 2));
    p.anchors_used = q.fused;
    uint32_t flags = uwb_v1_FilterStatusFlag_FILTER_STATUS_FIX_VALID;
    if (st.flags & kTrackCoasting) flags |= uwb_v1_FilterStatusFlag_FILTER_STATUS_COASTING;
    if (st.flags & kTrackFixedHeight) flags |= uwb_v1_FilterStatusFlag_FILTER_STATUS_FIXED_HEIGHT;
    if (st.flags & kTrackReacquired) flags |= uwb_v1_FilterStatusFlag_FILTER_STATUS_REACQUIRED;
    if (q.nlos != 0) flags |= uwb_v1_FilterStatusFlag_FILTER_STATUS_NLOS_SEEN;
    if (st.flags & kTrackUnderDetermined) flags |= uwb_v1_FilterStatusFlag_FILTER_STATUS_UNDER_DETERMINED;
    if (st.flags & kTrackStill) flags |= uwb_v1_FilterStatusFlag_FILTER_STATUS_STILL;
    p.filter_status = flags;
    p.round_id = r.round_id;
    session_->Queue(pm).IgnoreError();  // as above: best effort, the next round reports again
  }
  const float rate = schedule().report_rate_hz;
  if (rate <= 0 || now_ns >= next_report_ns_) {
    session_->Flush().IgnoreError();  // UDP, best effort: a lost batch is superseded by the next
    next_report_ns_ = rate > 0 ? now_ns + int64_t(1e9 / double(rate)) : now_ns;
  }
}

}  // namespace uwb
