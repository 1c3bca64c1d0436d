#include "firmware/app/anchor_responder.h"

#include "core/ranging/twr.h"
#include "firmware/app/twr_timing.h"

namespace uwb {

uint32_t AnchorResponder::Start(const Settings& settings) {
  settings_ = settings;
  running_ = true;
  for (auto& t : tags_) t = TagEntry{};
  Listen();
  return kNoTimeout;
}

void AnchorResponder::Resume() {
  running_ = true;
  Listen();
}

void AnchorResponder::Stop() {
  running_ = false;
  radio_->Idle();
}

// Ignored: StartReceive fails only while a transmission is pending (hal/radio.h), and that
// transmission's kPacketSent event calls Listen() again.
void AnchorResponder::Listen() { radio_->StartReceive(0).IgnoreError(); }

uint32_t AnchorResponder::OnEvent(hal::RadioEvent event) {
  if (!running_) return kNoTimeout;
  switch (event) {
    case hal::RadioEvent::kPacketReceived:
      ++counters_.rx_frames;
      HandleFrame();  // re-enables RX (directly or through rx_after_tx)
      break;
    case hal::RadioEvent::kPacketSent:
      break;  // rx_after_tx already listens
    case hal::RadioEvent::kReceiveFailed:
      ++counters_.rx_errors;
      Listen();
      break;
    case hal::RadioEvent::kReceiveTimeout:
    case hal::RadioEvent::kTimeout:
      Listen();
      break;
  }
  return kNoTimeout;
}

void AnchorResponder::HandleFrame() {
  const uint64_t rx_ts = radio_->RxTimestamp();
  const size_t len = radio_->ReadRxFrame(buf_.data(), buf_.size());
  TwrFrame f;
  if (!DecodeTwrFrame(std::span<const uint8_t>(buf_.data(), len), &f).ok()) {
    ++counters_.bad_frames;
    Listen();
    return;
  }
  if (f.mac.pan != settings_.pan) {
    ++counters_.ignored_frames;
    Listen();
    return;
  }
  if (f.function == TwrFunction::kPoll) {
    HandlePoll(f, rx_ts);
  } else if (f.function == TwrFunction::kFinal) {
    HandleFinal(f, rx_ts);
  } else {
    ++counters_.ignored_frames;
    Listen();
  }
}

AnchorResponder::TagEntry* AnchorResponder::FindTag(uint16_t tag) {
  for (auto& t : tags_) {
    if (t.used && t.tag == tag) return &t;
  }
  return nullptr;
}

AnchorResponder::TagEntry* AnchorResponder::InsertTag(uint16_t tag) {
  TagEntry* victim = &tags_[0];
  for (auto& t : tags_) {
    if (!t.used) {
      victim = &t;
      break;
    }
    if (t.last_use < victim->last_use) victim = &t;
  }
  *victim = TagEntry{};
  victim->tag = tag;
  victim->used = true;
  return victim;
}

void AnchorResponder::HandlePoll(const TwrFrame& f, uint64_t rx_ts) {
  const PollPayload& p = f.poll;
  int slot = -1;
  const bool one_to_many = (p.flags & kPollFlagOneToMany) != 0;
  if (one_to_many) {
    if (f.mac.dst == kBroadcastAddress) {
      for (size_t i = 0; i < p.count; ++i) {
        if (p.anchors[i] == settings_.address) {
          slot = static_cast<int>(i);
          break;
        }
      }
    }
  } else if (f.mac.dst == settings_.address && p.count == 0) {
    slot = 0;
  }
  if (slot < 0) {
    ++counters_.ignored_frames;
    Listen();
    return;
  }
  const double delay_us =
      double(p.first_reply_us) + double(slot) * double(p.slot_spacing_us);
  const uint64_t requested = DeviceTimeAdd(rx_ts, UsToDeviceTicks(delay_us));

  ResponsePayload r;
  r.round = p.round;
  r.poll_rx_by_anchor = rx_ts;
  r.response_tx_by_anchor = DelayedTxTimestamp(requested, settings_.tx_antenna_delay_ticks);
  TagEntry* e = FindTag(f.mac.src);
  if (e == nullptr) e = InsertTag(f.mac.src);
  if (one_to_many && e->final_valid) {
    r.prev_round = e->round;
    r.prev_final_valid = true;
    r.prev_final_rx_by_anchor = e->final_rx;
  }
  e->round = p.round;
  e->final_valid = false;
  e->last_use = ++use_clock_;

  MacHeader mac{seq_++, settings_.pan, f.mac.src, settings_.address};
  const Result<size_t> n = EncodeResponse(mac, r, buf_);
  if (!n.ok()) {
    Listen();
    return;
  }
  hal::TxRequest req;
  req.delayed = true;
  req.tx_time_ticks = requested;
  req.rx_after_tx = true;  // listen for the final (or the next poll)
  if (!radio_->Transmit(buf_.data(), n.value(), req).ok()) {
    ++counters_.late_tx;
    Listen();
    return;
  }
  ++counters_.tx_frames;
  ++counters_.polls_answered;
}

void AnchorResponder::HandleFinal(const TwrFrame& f, uint64_t rx_ts) {
  const bool for_us = f.mac.dst == settings_.address || f.mac.dst == kBroadcastAddress;
  TagEntry* e = for_us ? FindTag(f.mac.src) : nullptr;
  if (e == nullptr || e->round != f.final_msg.round) {
    if (for_us) {
      ++counters_.unknown_finals;
    } else {
      ++counters_.ignored_frames;
    }
    Listen();
    return;
  }
  ++counters_.finals;
  e->final_rx = rx_ts;
  e->final_valid = true;
  if ((f.final_msg.flags & kFinalFlagWantReport) == 0 || f.mac.dst != settings_.address) {
    Listen();
    return;
  }
  ReportPayload rep;
  rep.round = f.final_msg.round;
  rep.final_rx_by_anchor = rx_ts;
  e->final_valid = false;  // consumed by the report
  MacHeader mac{seq_++, settings_.pan, f.mac.src, settings_.address};
  const Result<size_t> n = EncodeReport(mac, rep, buf_);
  hal::TxRequest req;
  req.rx_after_tx = true;
  if (!n.ok() || !radio_->Transmit(buf_.data(), n.value(), req).ok()) {
    Listen();
    return;
  }
  ++counters_.tx_frames;
  ++counters_.reports_sent;
}

}  // namespace uwb
