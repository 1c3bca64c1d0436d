#include "firmware/app/tag_ranging.h"

#include "core/ranging/twr.h"

namespace uwb {
namespace {

constexpr uint32_t kTxGuardUs = 3000;  // a frame we asked for must be sent within this

void FillSample(RangeSample* s, const Result<TofResult>& tof, const hal::RxDiagnostics& d,
                uint64_t poll_rx, uint64_t response_tx) {
  s->reply_ticks = double(DeviceTimeDiff(response_tx, poll_rx));
  s->rx_dbm = d.rx_dbm;
  s->fp_dbm = d.fp_dbm;
  s->clock_offset_ppm = d.clock_offset_ppm;
  if (!tof.ok()) {
    s->status = SampleStatus::kImplausible;
    return;
  }
  s->status = SampleStatus::kOk;
  s->tof_ticks = tof->tof_ticks;
  s->range_m = tof->range_m;
}

}  // namespace

Status TagRanging::Configure(const Settings& settings) {
  if (busy()) return Status(StatusCode::kFailedPrecondition, "ranging round in progress");
  if (settings.anchor_count > kMaxPollAnchors) {
    return Status(StatusCode::kInvalidArgument, "too many anchors");
  }
  settings_ = settings;
  prev_ = RoundMemory{};
  return Status::Ok();
}

Status TagRanging::SetAnchors(std::span<const uint16_t> anchors) {
  if (busy()) return Status(StatusCode::kFailedPrecondition, "ranging round in progress");
  if (anchors.size() > kMaxPollAnchors) return Status(StatusCode::kInvalidArgument, "too many anchors");
  settings_.anchor_count = static_cast<uint8_t>(anchors.size());
  for (size_t i = 0; i < anchors.size(); ++i) settings_.anchors[i] = anchors[i];
  return Status::Ok();
}

void TagRanging::Abort() {
  if (state_ != State::kIdle) radio_->Idle();
  state_ = State::kIdle;
  prev_ = RoundMemory{};
}

uint32_t TagRanging::Remaining(uint64_t deadline_ticks) const {
  return DeviceTicksToUsCeil(DeviceTimeDiff(deadline_ticks, radio_->DeviceTime()));
}

bool TagRanging::ReadFrame(TwrFrame* f) {
  const size_t len = radio_->ReadRxFrame(buf_.data(), buf_.size());
  ++pending_.frames_received;
  if (!DecodeTwrFrame(std::span<const uint8_t>(buf_.data(), len), f).ok()) {
    ++counters_.bad_frames;
    return false;
  }
  if (f->mac.pan != settings_.pan || f->mac.dst != settings_.address) {
    ++counters_.unexpected_frames;
    return false;
  }
  return true;
}

void TagRanging::BeginResult(uint32_t round_id, uint64_t poll_tx) {
  pending_.has_ranges = true;
  pending_.round_id = round_id;
  pending_.poll_tx_ticks = poll_tx;
  pending_.count = settings_.anchor_count;
  for (size_t i = 0; i < pending_.count; ++i) {
    pending_.samples[i] = RangeSample{};
    pending_.samples[i].anchor = settings_.anchors[i];
  }
}

uint32_t TagRanging::StartRound() {
  if (busy() || settings_.anchor_count == 0) return kNoTimeout;
  ++round_id_;
  round_ = static_cast<uint8_t>(round_id_);
  pending_ = RoundResult{};
  ++counters_.rounds;
  if (settings_.method == RangingMethod::kOneToManyDsTwr) return StartOneToMany();
  BeginResult(round_id_, 0);
  index_ = 0;
  return StartExchange();
}

uint32_t TagRanging::Finish() {
  state_ = State::kIdle;
  result_ = pending_;
  return kNoTimeout;
}

uint32_t TagRanging::OnEvent(hal::RadioEvent event) {
  if (event == hal::RadioEvent::kReceiveFailed) {
    ++counters_.rx_errors;
    ++pending_.rx_errors;
  }
  if (event == hal::RadioEvent::kReceiveTimeout) ++pending_.rx_timeouts;
  switch (state_) {
    case State::kIdle:
      return kNoTimeout;
    case State::kPollTx:
      if (event == hal::RadioEvent::kPacketSent) {
        poll_tx_ = radio_->TxTimestamp();
        const TwrTiming& t = settings_.timing;
        if (settings_.method == RangingMethod::kOneToManyDsTwr) {
          const double last_slot_us =
              double(t.first_reply_us) + double(settings_.anchor_count - 1) * t.slot_spacing_us;
          final_req_ = DeviceTimeAdd(poll_tx_, UsToDeviceTicks(last_slot_us + t.final_gap_us));
          deadline_ = DeviceTimeAdd(poll_tx_, UsToDeviceTicks(last_slot_us + t.rx_tail_us));
          cur_.poll_tx = poll_tx_;
          state_ = State::kCollect;
        } else {
          deadline_ = DeviceTimeAdd(poll_tx_, UsToDeviceTicks(double(t.first_reply_us) + t.rx_tail_us));
          state_ = State::kWaitResponse;
        }
        return Remaining(deadline_);
      }
      if (event == hal::RadioEvent::kTimeout) {  // the radio never sent the poll
        ++counters_.timeouts;
        radio_->Idle();
        if (settings_.method == RangingMethod::kOneToManyDsTwr) {
          FinishOneToMany(false);
          return Finish();
        }
        return NextAnchor(SampleStatus::kTimeout);
      }
      return kTxGuardUs;
    case State::kCollect:
      return OnCollect(event);
    case State::kFinalTx:
      if (event == hal::RadioEvent::kPacketSent || event == hal::RadioEvent::kTimeout) {
        const bool sent = event == hal::RadioEvent::kPacketSent;
        if (!sent) {
          ++counters_.timeouts;
          radio_->Idle();
        }
        FinishOneToMany(sent);
        return Finish();
      }
      return kTxGuardUs;
    case State::kWaitResponse:
      return OnWaitResponse(event);
    case State::kDsFinalTx:
      if (event == hal::RadioEvent::kPacketSent) {
        const uint64_t final_tx = radio_->TxTimestamp();
        deadline_ = DeviceTimeAdd(final_tx, UsToDeviceTicks(settings_.timing.report_timeout_us));
        state_ = State::kWaitReport;
        return Remaining(deadline_);
      }
      if (event == hal::RadioEvent::kTimeout) {
        ++counters_.timeouts;
        radio_->Idle();
        return NextAnchor(SampleStatus::kTimeout);
      }
      return kTxGuardUs;
    case State::kWaitReport:
      return OnWaitReport(event);
  }
  return kNoTimeout;
}

// ---- one-to-many ---------------------------------------------------------------------------------

uint32_t TagRanging::StartOneToMany() {
  cur_ = RoundMemory{};
  cur_.round = round_;
  cur_.count = settings_.anchor_count;
  cur_.anchors = settings_.anchors;
  pending_.has_ranges = false;
  if (prev_.valid) {
    // The ranges of the previous round complete during this one.
    const Settings keep = settings_;
    settings_.anchor_count = prev_.count;
    settings_.anchors = prev_.anchors;
    BeginResult(round_id_ - 1, prev_.poll_tx);
    settings_ = keep;
  }
  PollPayload p;
  p.round = round_;
  p.flags = kPollFlagDoubleSided | kPollFlagOneToMany;
  p.first_reply_us = settings_.timing.first_reply_us;
  p.slot_spacing_us = settings_.timing.slot_spacing_us;
  p.count = settings_.anchor_count;
  p.anchors = settings_.anchors;
  const MacHeader mac{seq_++, settings_.pan, kBroadcastAddress, settings_.address};
  const Result<size_t> n = EncodePoll(mac, p, buf_);
  hal::TxRequest req;
  req.rx_after_tx = true;
  if (!n.ok() || !radio_->Transmit(buf_.data(), n.value(), req).ok()) {
    FinishOneToMany(false);
    return Finish();
  }
  ++pending_.frames_sent;
  state_ = State::kPollTx;
  return kTxGuardUs;
}

uint32_t TagRanging::OnCollect(hal::RadioEvent event) {
  if (event == hal::RadioEvent::kTimeout) {
    ++counters_.timeouts;
    return SendBroadcastFinal();
  }
  if (event == hal::RadioEvent::kPacketReceived) {
    TwrFrame f;
    const uint64_t rx_ts = radio_->RxTimestamp();
    if (ReadFrame(&f)) {
      int j = -1;
      for (size_t i = 0; i < cur_.count; ++i) {
        if (cur_.anchors[i] == f.mac.src) j = static_cast<int>(i);
      }
      if (f.function != TwrFunction::kResponse || f.response.round != cur_.round || j < 0 ||
          cur_.slots[size_t(j)].valid) {
        ++counters_.unexpected_frames;
      } else {
        AnchorSlot& s = cur_.slots[size_t(j)];
        s.valid = true;
        s.response_rx = rx_ts;
        s.poll_rx = f.response.poll_rx_by_anchor;
        s.response_tx = f.response.response_tx_by_anchor;
        s.diag = radio_->ReadRxDiagnostics();
        // Complete the previous round's exchange with this anchor.
        if (prev_.valid && pending_.has_ranges && f.response.prev_final_valid &&
            f.response.prev_round == prev_.round) {
          for (size_t k = 0; k < prev_.count; ++k) {
            if (prev_.anchors[k] != f.mac.src || !prev_.slots[k].valid) continue;
            const AnchorSlot& ps = prev_.slots[k];
            DsTwrTimestamps ts;
            ts.poll_tx_by_tag = prev_.poll_tx;
            ts.poll_rx_by_anchor = ps.poll_rx;
            ts.response_tx_by_anchor = ps.response_tx;
            ts.response_rx_by_tag = ps.response_rx;
            ts.final_tx_by_tag = prev_.final_tx;
            ts.final_rx_by_anchor = f.response.prev_final_rx_by_anchor;
            FillSample(&pending_.samples[k], DsTwrTofAsymmetric(ts), ps.diag, ps.poll_rx, ps.response_tx);
          }
        }
        bool all = true;
        for (size_t i = 0; i < cur_.count; ++i) all = all && cur_.slots[i].valid;
        if (all) return SendBroadcastFinal();
      }
    }
  }
  if (event == hal::RadioEvent::kPacketSent) return Remaining(deadline_);  // stray, keep waiting
  const uint32_t left = Remaining(deadline_);
  if (left == 0) return SendBroadcastFinal();
  Listen();
  return left;
}

uint32_t TagRanging::SendBroadcastFinal() {
  FinalPayload fp;
  fp.round = cur_.round;
  const MacHeader mac{seq_++, settings_.pan, kBroadcastAddress, settings_.address};
  const Result<size_t> n = EncodeFinal(mac, fp, buf_);
  hal::TxRequest req;
  req.delayed = true;
  req.tx_time_ticks = final_req_;
  if (!n.ok() || !radio_->Transmit(buf_.data(), n.value(), req).ok()) {
    ++counters_.late_tx;
    radio_->Idle();
    FinishOneToMany(false);
    return Finish();
  }
  ++pending_.frames_sent;
  state_ = State::kFinalTx;
  return kTxGuardUs;
}

void TagRanging::FinishOneToMany(bool final_sent) {
  if (final_sent) {
    cur_.final_tx = radio_->TxTimestamp();
    cur_.valid = true;
  }
  if (pending_.has_ranges) {
    // Only the previous round's anchors this round polled too could complete (SetAnchors()).
    size_t kept = 0;
    for (size_t i = 0; i < pending_.count; ++i) {
      bool polled = false;
      for (size_t j = 0; j < cur_.count; ++j) polled = polled || cur_.anchors[j] == pending_.samples[i].anchor;
      if (polled) pending_.samples[kept++] = pending_.samples[i];
    }
    pending_.count = kept;
    pending_.has_ranges = kept > 0;
  }
  prev_ = cur_;  // an invalid cur_ makes the next round report nothing
}

// ---- SS-TWR and DS-TWR, one anchor at a time -------------------------------------------------------

uint32_t TagRanging::StartExchange() {
  while (index_ < settings_.anchor_count) {
    exchange_ = AnchorSlot{};
    PollPayload p;
    p.round = round_;
    p.flags = settings_.method == RangingMethod::kDsTwr ? kPollFlagDoubleSided : 0;
    p.first_reply_us = settings_.timing.first_reply_us;
    p.count = 0;
    const MacHeader mac{seq_++, settings_.pan, settings_.anchors[index_], settings_.address};
    const Result<size_t> n = EncodePoll(mac, p, buf_);
    hal::TxRequest req;
    req.rx_after_tx = true;
    if (n.ok() && radio_->Transmit(buf_.data(), n.value(), req).ok()) {
      ++pending_.frames_sent;
      state_ = State::kPollTx;
      return kTxGuardUs;
    }
    pending_.samples[index_].status = SampleStatus::kRxError;
    ++index_;
  }
  return Finish();
}

uint32_t TagRanging::NextAnchor(SampleStatus status) {
  if (index_ < pending_.count && status != SampleStatus::kOk &&
      pending_.samples[index_].status != SampleStatus::kImplausible) {
    pending_.samples[index_].status = status;
  }
  ++index_;
  return StartExchange();
}

uint32_t TagRanging::OnWaitResponse(hal::RadioEvent event) {
  if (event == hal::RadioEvent::kTimeout) {
    ++counters_.timeouts;
    radio_->Idle();
    return NextAnchor(SampleStatus::kTimeout);
  }
  if (event == hal::RadioEvent::kPacketReceived) {
    TwrFrame f;
    const uint64_t rx_ts = radio_->RxTimestamp();
    if (ReadFrame(&f)) {
      if (f.function != TwrFunction::kResponse || f.mac.src != settings_.anchors[index_] ||
          f.response.round != round_) {
        ++counters_.unexpected_frames;
      } else {
        const hal::RxDiagnostics d = radio_->ReadRxDiagnostics();
        if (settings_.method == RangingMethod::kSsTwr) {
          SsTwrTimestamps ts;
          ts.poll_tx_by_tag = poll_tx_;
          ts.poll_rx_by_anchor = f.response.poll_rx_by_anchor;
          ts.response_tx_by_anchor = f.response.response_tx_by_anchor;
          ts.response_rx_by_tag = rx_ts;
          FillSample(&pending_.samples[index_],
                     SsTwrTofCorrected(ts, double(d.clock_offset_ppm) * 1e-6), d,
                     ts.poll_rx_by_anchor, ts.response_tx_by_anchor);
          return NextAnchor(SampleStatus::kOk);
        }
        exchange_.valid = true;
        exchange_.response_rx = rx_ts;
        exchange_.poll_rx = f.response.poll_rx_by_anchor;
        exchange_.response_tx = f.response.response_tx_by_anchor;
        exchange_.diag = d;
        FinalPayload fp;
        fp.round = round_;
        fp.flags = kFinalFlagWantReport;
        const MacHeader mac{seq_++, settings_.pan, settings_.anchors[index_], settings_.address};
        const Result<size_t> n = EncodeFinal(mac, fp, buf_);
        hal::TxRequest req;
        req.delayed = true;
        req.tx_time_ticks = DeviceTimeAdd(rx_ts, UsToDeviceTicks(settings_.timing.ds_final_reply_us));
        req.rx_after_tx = true;
        if (!n.ok() || !radio_->Transmit(buf_.data(), n.value(), req).ok()) {
          ++counters_.late_tx;
          radio_->Idle();
          return NextAnchor(SampleStatus::kRxError);
        }
        ++pending_.frames_sent;
        state_ = State::kDsFinalTx;
        return kTxGuardUs;
      }
    }
  }
  const uint32_t left = Remaining(deadline_);
  if (left == 0) {
    radio_->Idle();
    return NextAnchor(event == hal::RadioEvent::kReceiveFailed ? SampleStatus::kRxError
                                                               : SampleStatus::kTimeout);
  }
  Listen();
  return left;
}

uint32_t TagRanging::OnWaitReport(hal::RadioEvent event) {
  if (event == hal::RadioEvent::kTimeout) {
    ++counters_.timeouts;
    radio_->Idle();
    return NextAnchor(SampleStatus::kTimeout);
  }
  if (event == hal::RadioEvent::kPacketReceived) {
    TwrFrame f;
    if (ReadFrame(&f)) {
      if (f.function != TwrFunction::kReport || f.mac.src != settings_.anchors[index_] ||
          f.report.round != round_) {
        ++counters_.unexpected_frames;
      } else {
        DsTwrTimestamps ts;
        ts.poll_tx_by_tag = poll_tx_;
        ts.poll_rx_by_anchor = exchange_.poll_rx;
        ts.response_tx_by_anchor = exchange_.response_tx;
        ts.response_rx_by_tag = exchange_.response_rx;
        ts.final_tx_by_tag = radio_->TxTimestamp();
        ts.final_rx_by_anchor = f.report.final_rx_by_anchor;
        FillSample(&pending_.samples[index_], DsTwrTofAsymmetric(ts), exchange_.diag,
                   exchange_.poll_rx, exchange_.response_tx);
        return NextAnchor(SampleStatus::kOk);
      }
    }
  }
  const uint32_t left = Remaining(deadline_);
  if (left == 0) {
    radio_->Idle();
    return NextAnchor(SampleStatus::kTimeout);
  }
  Listen();
  return left;
}

}  // namespace uwb
