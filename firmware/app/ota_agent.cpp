#include "firmware/app/ota_agent.h"

#include <cstring>

#include "core/common/c_string.h"
#include "firmware/app/npb_enum.h"

namespace uwb {
namespace {

constexpr uint8_t kProgressFormat = 1;
constexpr size_t kProgressBytes = 10 + ota::kImageHeaderBytes;  // format, slot, image id, bytes, header
static_assert(kProgressBytes + kRecordHeaderBytes <= kOtaProgressSlotBytes, "progress record fits");

void Put32(uint8_t* p, uint32_t v) {
  for (int i = 0; i < 4; ++i) p[i] = uint8_t(v >> (8 * i));
}
uint32_t Get32(const uint8_t* p) {
  return uint32_t(p[0]) | (uint32_t(p[1]) << 8) | (uint32_t(p[2]) << 16) | (uint32_t(p[3]) << 24);
}

void WriteVersion(char* dst, size_t cap, const ota::FirmwareVersion& v) {
  char text[24];
  const Result<size_t> n = ota::FormatVersion(v, text);
  CopyCString(dst, cap, n.ok() ? text : "");
}

bool SameVersion(const ota::FirmwareVersion& a, const ota::FirmwareVersion& b) {
  return ota::CompareVersions(a, b) == 0;
}

}  // namespace

int OtaAgent::InactiveSlot() const { return (running_slot_ + 1) % flash_->SlotCount(); }

void OtaAgent::Start(const OtaAgentSettings& settings, UplinkSink* sink, int64_t now_ns) {
  settings_ = settings;
  sink_ = sink;
  state_ = uwb_v1_OtaState_OTA_STATE_IDLE;
  error_ = uwb_v1_OtaError_OTA_ERROR_NONE;
  detail_ = "";
  reset_requested_ = false;
  has_download_ = offered_ = false;
  image_id_ = 0;
  bytes_ = size_ = 0;
  window_deadline_ns_ = trial_deadline_ns_ = INT64_MAX;
  repeats_left_ = 0;
  repeat_due_ns_ = kRepeatUnscheduled;
  gap_requested_at_ = UINT32_MAX;
  held_ = held_base_ = 0;
  running_version_ = settings.factory_version;
  if (flash_ == nullptr) return;
  running_slot_ = flash_->RunningSlot();
  running_version_ = SlotVersion(*flash_, running_slot_, settings.factory_version);
  record_ = boot_.Load(running_slot_);
  if (record_.trial_slot == running_slot_) {
    image_id_ = record_.trial_image_id;
    image_version_ = record_.trial_version;
    trial_deadline_ns_ = now_ns + settings.health_check_ns;
    SetState(uwb_v1_OtaState_OTA_STATE_TRIAL);
  } else if (record_.last_state != 0) {
    image_id_ = record_.last_image_id;
    image_version_ = record_.last_version;
    SetState(static_cast<uwb_v1_OtaState>(record_.last_state), static_cast<uwb_v1_OtaError>(record_.last_error),
             record_.last_state == uwb_v1_OtaState_OTA_STATE_ROLLED_BACK ? "rolled back to the previous image" : "");
  }
  const uint32_t reported_id = image_id_;
  const ota::FirmwareVersion reported_version = image_version_;
  if (!LoadProgress()) return;
  // A download into the slot that runs now, or into the confirmed fallback, is over or stale.
  if (slot_ == running_slot_ || slot_ == record_.confirmed_slot || slot_ >= flash_->SlotCount() ||
      state_ == uwb_v1_OtaState_OTA_STATE_TRIAL) {
    // Ignored: a stale record that cannot be cleared is recognised again at the next boot.
    ClearProgress().IgnoreError();
    image_id_ = reported_id;  // the status stays about the trial / the last outcome
    image_version_ = reported_version;
    bytes_ = size_ = 0;
    return;
  }
  image_version_ = header_.version;
  if (bytes_ >= size_) {
    Verify();
    return;
  }
  SetState(uwb_v1_OtaState_OTA_STATE_DOWNLOADING);  // waiting for the gateway's offer to resume
}

bool OtaAgent::LoadProgress() {
  std::array<uint8_t, kProgressBytes> b{};
  const Result<size_t> n = progress_store_.Load(b);
  if (!n.ok() || n.value() != kProgressBytes || b[0] != kProgressFormat) return false;
  const uint32_t id = Get32(&b[2]);
  if (id == 0) return false;
  std::memcpy(header_bytes_.data(), &b[10], ota::kImageHeaderBytes);
  const Result<ota::ImageHeader> h = ota::DecodeImageHeader(header_bytes_);
  if (!h.ok()) return false;
  header_ = h.value();
  slot_ = b[1];
  image_id_ = id;
  size_ = uint32_t(ota::kImageHeaderBytes) + header_.payload_size;
  bytes_ = Get32(&b[6]);
  if (bytes_ > size_) bytes_ = 0;
  has_download_ = true;
  return true;
}

Status OtaAgent::SaveProgress() {
  std::array<uint8_t, kProgressBytes> b{};
  b[0] = kProgressFormat;
  b[1] = uint8_t(slot_);
  Put32(&b[2], image_id_);
  Put32(&b[6], bytes_);
  std::memcpy(&b[10], header_bytes_.data(), ota::kImageHeaderBytes);
  return progress_store_.Save(b);
}

Status OtaAgent::ClearProgress() {
  has_download_ = offered_ = false;
  std::array<uint8_t, kProgressBytes> b{};
  b[0] = kProgressFormat;  // image id 0: none
  return progress_store_.Save(b);
}

void OtaAgent::SetState(uwb_v1_OtaState state, uwb_v1_OtaError error, const char* detail) {
  state_ = state;
  error_ = error;
  detail_ = detail;
  SendStatus();
  // A state the gateway waits for (no other report follows it by itself) is repeated: a lost
  // datagram would leave the gateway's view wrong until its timeout.
  const bool waited_for = state == uwb_v1_OtaState_OTA_STATE_READY || state == uwb_v1_OtaState_OTA_STATE_APPLIED ||
                          state == uwb_v1_OtaState_OTA_STATE_ROLLED_BACK || state == uwb_v1_OtaState_OTA_STATE_FAILED;
  repeats_left_ = waited_for ? kStatusRepeats : 0;
  repeat_due_ns_ = kRepeatUnscheduled;
}

void OtaAgent::SendStatus() {
  status_pending_ = !SendOtaStatus(state_, error_, image_id_, bytes_, image_version_, detail_);
}

bool OtaAgent::SendOtaStatus(uwb_v1_OtaState state, uwb_v1_OtaError error, uint32_t image_id, uint32_t bytes,
                             const ota::FirmwareVersion& version, const char* detail) {
  if (sink_ == nullptr || !sink_->accepting_reports()) return false;
  uwb_v1_UplinkMessage m = uwb_v1_UplinkMessage_init_zero;
  m.which_item = uwb_v1_UplinkMessage_ota_status_tag;
  uwb_v1_OtaStatus& s = m.item.ota_status;
  s.state = state;
  s.error = error;
  s.image_id = image_id;
  s.bytes_received = bytes;
  if (image_id != 0) WriteVersion(s.image_version, sizeof s.image_version, version);
  WriteVersion(s.running_version, sizeof s.running_version, running_version_);
  CopyCString(s.error_detail, sizeof s.error_detail, detail);
  return sink_->Queue(m).ok() && sink_->Flush().ok();
}

void OtaAgent::Refuse(const uwb_v1_OtaOffer& offer, uwb_v1_OtaError error, const char* detail) {
  // A refusal is about the offered image only: the agent's state (a download in progress, a trial)
  // does not change. Best effort: the offer came over the session, which takes uplinks.
  ++offers_refused_;
  ota::FirmwareVersion v;
  const Result<ota::FirmwareVersion> parsed = ota::ParseVersion(offer.version, std::strlen(offer.version));
  if (parsed.ok()) v = parsed.value();
  SendOtaStatus(uwb_v1_OtaState_OTA_STATE_FAILED, error, offer.image_id, 0, v, detail);
}

void OtaAgent::OnOffer(const uwb_v1_OtaOffer& offer, int64_t now_ns) {
  const uint32_t id = offer.image_id;
  if (flash_ == nullptr) return Refuse(offer, uwb_v1_OtaError_OTA_ERROR_INCOMPATIBLE, "board: no image flash");
  if (state_ == uwb_v1_OtaState_OTA_STATE_TRIAL) {
    return Refuse(offer, uwb_v1_OtaError_OTA_ERROR_BUSY, "board: an image is on trial");
  }
  if (record_.trial_slot != kNoSlot) {
    return Refuse(offer, uwb_v1_OtaError_OTA_ERROR_BUSY, "board: an applied image waits for its reset");
  }
  if (offer.which_source != uwb_v1_OtaOffer_from_gateway_tag || !offer.source.from_gateway) {
    return Refuse(offer, uwb_v1_OtaError_OTA_ERROR_DOWNLOAD, "source: only from_gateway is supported");
  }
  if (id == 0) return Refuse(offer, uwb_v1_OtaError_OTA_ERROR_DOWNLOAD, "image_id: 0");
  if (offer.header.size != ota::kImageHeaderBytes) {
    return Refuse(offer, uwb_v1_OtaError_OTA_ERROR_INCOMPATIBLE, "header: not 160 bytes");
  }
  const Result<ota::ImageHeader> h =
      ota::DecodeImageHeader(std::span<const uint8_t>(offer.header.bytes, offer.header.size));
  if (!h.ok()) return Refuse(offer, uwb_v1_OtaError_OTA_ERROR_INCOMPATIBLE, h.status().message());
  const ota::ImageHeader& header = h.value();
  if (uint64_t{offer.size_bytes} != uint64_t{ota::kImageHeaderBytes} + header.payload_size) {
    return Refuse(offer, uwb_v1_OtaError_OTA_ERROR_SIZE_MISMATCH, "size_bytes: not 160 + the header's payload size");
  }
  if (std::memcmp(offer.sha256, header.payload_sha256.data(), ota::kSha256Bytes) != 0) {
    return Refuse(offer, uwb_v1_OtaError_OTA_ERROR_HASH_MISMATCH, "sha256: differs from the header's");
  }
  const Result<ota::FirmwareVersion> v = ota::ParseVersion(offer.version, std::strlen(offer.version));
  if (!v.ok() || !SameVersion(v.value(), header.version)) {
    return Refuse(offer, uwb_v1_OtaError_OTA_ERROR_INCOMPATIBLE, "version: differs from the header's");
  }
  if (offer.chunk_size < kMinChunkBytes || offer.chunk_size > kMaxChunkBytes) {
    return Refuse(offer, uwb_v1_OtaError_OTA_ERROR_DOWNLOAD, "chunk_size: outside 64..1024");
  }
  if (offer.window_chunks < 1 || offer.window_chunks > kMaxWindowChunks) {
    return Refuse(offer, uwb_v1_OtaError_OTA_ERROR_DOWNLOAD, "window_chunks: outside 1..16");
  }
  if (size_t{offer.size_bytes} > flash_->SlotSize()) {
    return Refuse(offer, uwb_v1_OtaError_OTA_ERROR_INCOMPATIBLE, "size_bytes: larger than the image slot");
  }
  if (settings_.release_key_count == 0) {
    return Refuse(offer, uwb_v1_OtaError_OTA_ERROR_SIGNATURE, "board: no release key provisioned");
  }
  const ota::ImageAcceptance acceptance{settings_.hardware_revision, record_.min_security_version};
  const Status c = ota::CheckImageHeader(
      header, acceptance, std::span<const ota::ReleasePublicKey>(settings_.release_keys, settings_.release_key_count));
  if (!c.ok()) {
    uwb_v1_OtaError e = uwb_v1_OtaError_OTA_ERROR_SIGNATURE;
    if (c.code() == StatusCode::kFailedPrecondition) e = uwb_v1_OtaError_OTA_ERROR_INCOMPATIBLE;
    if (c.code() == StatusCode::kOutOfRange) e = uwb_v1_OtaError_OTA_ERROR_ANTI_ROLLBACK;
    return Refuse(offer, e, c.message());
  }

  chunk_size_ = offer.chunk_size;
  window_chunks_ = offer.window_chunks;
  window_timeout_ns_ = int64_t{offer.window_timeout_ms == 0 ? kDefaultWindowTimeoutMs : offer.window_timeout_ms} * 1'000'000;
  silent_windows_ = 0;
  last_chunk_ns_ = now_ns;
  held_ = 0;
  srtt_ns_ = rttvar_ns_ = retry_ns_ = 0;  // the offer's timeout until the first chunk is timed
  last_event_ns_ = now_ns;
  backed_off_ = false;
  const bool same = has_download_ && id == image_id_ &&
                    std::memcmp(header_bytes_.data(), offer.header.bytes, ota::kImageHeaderBytes) == 0;
  if (same && state_ == uwb_v1_OtaState_OTA_STATE_READY) {
    SendStatus();  // already complete and verified
    return;
  }
  if (!same) {
    // A new image (or another one): start over in the inactive slot. The record goes first, so a
    // cut anywhere below resumes from 0 bytes (which erases again).
    if (has_download_) ClearProgress().IgnoreError();  // Ignored: overwritten just below
    image_id_ = id;
    slot_ = InactiveSlot();
    std::memcpy(header_bytes_.data(), offer.header.bytes, ota::kImageHeaderBytes);
    header_ = header;
    image_version_ = header.version;
    size_ = offer.size_bytes;
    bytes_ = 0;
    if (!SaveProgress().ok()) {
      has_download_ = false;
      return SetState(uwb_v1_OtaState_OTA_STATE_FAILED, uwb_v1_OtaError_OTA_ERROR_FLASH, "storage: progress record not written");
    }
    has_download_ = true;
  }
  offered_ = true;
  if (bytes_ < ota::kImageHeaderBytes && !PrepareSlot()) return;
  held_base_ = bytes_;
  SetState(uwb_v1_OtaState_OTA_STATE_DOWNLOADING);
  if (bytes_ >= size_) return Verify();
  RequestWindow(now_ns);
}

bool OtaAgent::PrepareSlot() {
  bytes_ = 0;
  if (!flash_->Erase(slot_).ok()) {
    SetState(uwb_v1_OtaState_OTA_STATE_FAILED, uwb_v1_OtaError_OTA_ERROR_FLASH, "flash: erase failed");
    return false;
  }
  if (!flash_->Write(slot_, 0, header_bytes_.data(), header_bytes_.size()).ok()) {
    SetState(uwb_v1_OtaState_OTA_STATE_FAILED, uwb_v1_OtaError_OTA_ERROR_FLASH, "flash: header write failed");
    return false;
  }
  bytes_ = uint32_t(ota::kImageHeaderBytes);
  return true;
}

void OtaAgent::RequestWindow(int64_t now_ns) {
  const uint32_t window = chunk_size_ * window_chunks_;
  const uint32_t left = size_ - bytes_;
  window_end_ = bytes_ + (left < window ? left : window);
  window_deadline_ns_ = now_ns + RetryNs();
  // The chunks held beyond the first missing byte, counted from it now.
  const uint32_t shift = bytes_ >= held_base_ ? (bytes_ - held_base_) / chunk_size_ : 32;
  held_ = bytes_ < held_base_ || (bytes_ - held_base_) % chunk_size_ != 0 || shift >= 32 ? 0 : held_ >> shift;
  held_base_ = bytes_;
  if (sink_ == nullptr || !sink_->accepting_reports()) return;  // asked again at the deadline
  uwb_v1_UplinkMessage m = uwb_v1_UplinkMessage_init_zero;
  m.which_item = uwb_v1_UplinkMessage_ota_chunk_request_tag;
  m.item.ota_chunk_request.image_id = image_id_;
  m.item.ota_chunk_request.offset = bytes_;
  m.item.ota_chunk_request.length = window_end_ - bytes_;
  const uint32_t in_window = window_chunks_ >= 32 ? ~0u : (1u << window_chunks_) - 1;
  m.item.ota_chunk_request.have_mask = held_ & in_window;
  // Ignored: a lost request is a silent window; it is asked for again at the deadline.
  if (sink_->Queue(m).ok()) sink_->Flush().IgnoreError();
}

int64_t OtaAgent::RetryNs() const { return retry_ns_ > 0 ? retry_ns_ : window_timeout_ns_; }

void OtaAgent::ChunkStored(int64_t now_ns) {
  // The time since the last chunk (or the request / offer before it) is a sample of how far apart
  // this board's chunks come (the round trip, the gateway's pacing and its queue); a sample that
  // spans a timed-out window is not taken (it may be the old request's late chunk), and the
  // backed-off retry time stays until a clean sample. RFC 6298's estimator, in ns.
  const int64_t sample = now_ns - last_event_ns_;
  if (!backed_off_) {
    if (srtt_ns_ == 0) {
      srtt_ns_ = sample > 0 ? sample : 1;
      rttvar_ns_ = srtt_ns_ / 2;
    } else {
      const int64_t err = sample - srtt_ns_;
      srtt_ns_ += err / 8;
      rttvar_ns_ += ((err < 0 ? -err : err) - rttvar_ns_) / 4;
    }
    int64_t rto = srtt_ns_ + 4 * rttvar_ns_;
    if (rto < kMinRetryNs) rto = kMinRetryNs;
    retry_ns_ = rto < window_timeout_ns_ ? rto : window_timeout_ns_;
  }
  backed_off_ = false;
  last_event_ns_ = now_ns;
  last_chunk_ns_ = now_ns;
  silent_windows_ = 0;
  window_deadline_ns_ = now_ns + RetryNs();
}

bool OtaAgent::WriteChunk(uint32_t offset, const uwb_v1_OtaChunk& chunk) {
  if (flash_->Write(slot_, offset, chunk.data.bytes, chunk.data.size).ok()) return true;
  window_deadline_ns_ = INT64_MAX;
  // Ignored: the record keeps the bytes stored so far; a failed save keeps the older count.
  SaveProgress().IgnoreError();
  SetState(uwb_v1_OtaState_OTA_STATE_FAILED, uwb_v1_OtaError_OTA_ERROR_FLASH, "flash: write failed");
  return false;
}

void OtaAgent::OnChunk(const uwb_v1_OtaChunk& chunk, int64_t now_ns) {
  if (state_ != uwb_v1_OtaState_OTA_STATE_DOWNLOADING || !offered_ || chunk.image_id != image_id_) return;
  const uint32_t len = uint32_t(chunk.data.size);
  // A duplicate, or outside the image.
  if (len == 0 || chunk.offset < bytes_ || chunk.offset >= size_ || len > size_ - chunk.offset) return;
  if (chunk.offset > bytes_) {
    // Beyond a lost chunk. A whole chunk on the window's grid is held: written at its offset now
    // (the slot is erased; a reset rewrites the same bytes) and marked in held_, so the next
    // request's have_mask spares the gateway sending it again. The window is asked for again from
    // the gap at once, once per gap (the old window's chunks still arriving do not ask again); a
    // request that is lost too, or a lost last chunk, is asked for again at the deadline.
    const uint32_t rel = chunk.offset - held_base_;
    const uint32_t index = rel / chunk_size_;
    const bool on_grid = chunk.offset >= held_base_ && rel % chunk_size_ == 0 && index < 32 &&
                         (len == chunk_size_ || chunk.offset + len == size_);
    if (on_grid && ((held_ >> index) & 1u) == 0) {
      if (!WriteChunk(chunk.offset, chunk)) return;
      held_ |= 1u << index;
      ChunkStored(now_ns);
    }
    if (gap_requested_at_ != bytes_) {
      gap_requested_at_ = bytes_;
      RequestWindow(now_ns);
    }
    return;
  }
  if (!WriteChunk(bytes_, chunk)) return;
  bytes_ += len;
  // Chunks held beyond it now follow on without a gap.
  while (bytes_ < size_ && bytes_ >= held_base_ && (bytes_ - held_base_) % chunk_size_ == 0 &&
         (bytes_ - held_base_) / chunk_size_ < 32 && ((held_ >> ((bytes_ - held_base_) / chunk_size_)) & 1u)) {
    const uint32_t left = size_ - bytes_;
    bytes_ += left < chunk_size_ ? left : chunk_size_;
  }
  ChunkStored(now_ns);
  if (bytes_ == size_) {
    window_deadline_ns_ = INT64_MAX;
    if (!SaveProgress().ok()) {
      return SetState(uwb_v1_OtaState_OTA_STATE_FAILED, uwb_v1_OtaError_OTA_ERROR_FLASH, "storage: progress record not written");
    }
    return Verify();
  }
  if (bytes_ >= window_end_) {
    if (!SaveProgress().ok()) {
      window_deadline_ns_ = INT64_MAX;
      return SetState(uwb_v1_OtaState_OTA_STATE_FAILED, uwb_v1_OtaError_OTA_ERROR_FLASH, "storage: progress record not written");
    }
    SendStatus();  // after each window
    RequestWindow(now_ns);
  }
}

void OtaAgent::Verify() {
  window_deadline_ns_ = INT64_MAX;
  SetState(uwb_v1_OtaState_OTA_STATE_VERIFYING);
  const Result<ota::ImageHeader> h = VerifySlotImage(*flash_, slot_);
  if (h.ok() && std::memcmp(h.value().signature.data(), header_.signature.data(), ota::kSignatureBytes) == 0) {
    return SetState(uwb_v1_OtaState_OTA_STATE_READY);
  }
  // Ignored: a record that stays is verified again (and fails again) at the next boot.
  ClearProgress().IgnoreError();
  bytes_ = 0;
  SetState(uwb_v1_OtaState_OTA_STATE_FAILED,
           h.ok() || h.status().code() == StatusCode::kDataLoss ? uwb_v1_OtaError_OTA_ERROR_HASH_MISMATCH
                                                               : uwb_v1_OtaError_OTA_ERROR_FLASH,
           "payload: SHA-256 of the stored image differs from the header's");
}

uwb_v1_CommandResult OtaAgent::Apply() {
  if (flash_ == nullptr || state_ != uwb_v1_OtaState_OTA_STATE_READY) return uwb_v1_CommandResult_COMMAND_RESULT_REJECTED;
  BootRecord next = record_;
  next.confirmed_slot = uint8_t(running_slot_);
  next.trial_slot = uint8_t(slot_);
  next.trial_boots = 0;
  next.trial_image_id = image_id_;
  next.trial_security_version = header_.security_version;
  next.trial_version = header_.version;
  if (!boot_.Save(next).ok()) return uwb_v1_CommandResult_COMMAND_RESULT_REJECTED;
  record_ = next;
  // Ignored: the boot loader decides from the record; MarkBoot is the platform's own hint.
  flash_->MarkBoot(slot_).IgnoreError();
  return uwb_v1_CommandResult_COMMAND_RESULT_DONE;
}

void OtaAgent::OnWelcome() {
  if (state_ != uwb_v1_OtaState_OTA_STATE_IDLE && !reset_requested_) SendStatus();
}

uwb_v1_CommandResult OtaAgent::Abort() {
  if (state_ == uwb_v1_OtaState_OTA_STATE_TRIAL) {
    EndTrial(uwb_v1_OtaError_OTA_ERROR_ABORTED);
    return uwb_v1_CommandResult_COMMAND_RESULT_DONE;
  }
  if (flash_ != nullptr && record_.trial_slot != kNoSlot && record_.trial_slot != running_slot_) {
    // Applied but not reset yet: the trial is cancelled.
    BootRecord next = record_;
    next.trial_slot = kNoSlot;
    next.trial_boots = 0;
    if (boot_.Save(next).ok()) {
      record_ = next;
      flash_->MarkBoot(running_slot_).IgnoreError();  // Ignored: the running slot is valid
    }
  }
  window_deadline_ns_ = INT64_MAX;
  if (has_download_) ClearProgress().IgnoreError();  // Ignored: a stale record resumes only on its offer
  bytes_ = 0;
  SetState(uwb_v1_OtaState_OTA_STATE_FAILED, uwb_v1_OtaError_OTA_ERROR_ABORTED, "aborted by the gateway");
  return uwb_v1_CommandResult_COMMAND_RESULT_DONE;
}

void OtaAgent::EndTrial(uwb_v1_OtaError error) {
  BootRecord next = record_;
  next.trial_slot = kNoSlot;
  next.trial_boots = 0;
  next.last_state = uint8_t(uwb_v1_OtaState_OTA_STATE_ROLLED_BACK);
  next.last_error = uint8_t(error);
  next.last_image_id = record_.trial_image_id;
  next.last_version = record_.trial_version;
  // Ignored: unsaved, the boot loader sees a trial that already booted and rolls back anyway
  // (RESET_IN_TRIAL).
  if (boot_.Save(next).ok()) record_ = next;
  flash_->MarkBoot(record_.confirmed_slot).IgnoreError();  // Ignored: a valid slot
  trial_deadline_ns_ = INT64_MAX;
  reset_requested_ = true;
}

int64_t OtaAgent::Service(int64_t now_ns, const OtaHealth& health) {
  if (reset_requested_) return INT64_MAX;
  if (status_pending_) SendStatus();
  if (repeats_left_ > 0) {
    if (repeat_due_ns_ == kRepeatUnscheduled) {
      repeat_due_ns_ = now_ns + kStatusRepeatNs;
    } else if (now_ns >= repeat_due_ns_) {
      SendStatus();
      --repeats_left_;
      repeat_due_ns_ = repeats_left_ > 0 ? now_ns + kStatusRepeatNs : kRepeatUnscheduled;
    }
  }
  if (state_ == uwb_v1_OtaState_OTA_STATE_TRIAL) {
    if (health.session_up && health.config_acked && health.ranged) {
      BootRecord next = record_;
      next.confirmed_slot = uint8_t(running_slot_);
      next.trial_slot = kNoSlot;
      next.trial_boots = 0;
      if (next.trial_security_version > next.min_security_version) {
        next.min_security_version = next.trial_security_version;
      }
      next.last_state = uint8_t(uwb_v1_OtaState_OTA_STATE_APPLIED);
      next.last_error = uint8_t(uwb_v1_OtaError_OTA_ERROR_NONE);
      next.last_image_id = record_.trial_image_id;
      next.last_version = record_.trial_version;
      if (boot_.Save(next).ok()) {
        record_ = next;
        trial_deadline_ns_ = INT64_MAX;
        SetState(uwb_v1_OtaState_OTA_STATE_APPLIED);
      }
    } else if (now_ns >= trial_deadline_ns_) {
      EndTrial(uwb_v1_OtaError_OTA_ERROR_HEALTH_CHECK);
      return INT64_MAX;
    }
  }
  if (state_ == uwb_v1_OtaState_OTA_STATE_DOWNLOADING && offered_ && now_ns >= window_deadline_ns_) {
    // Short derived timeouts ask again often; the download fails only after kMaxWindowRetries
    // silent windows that also span kDownloadSilenceNs (8 x the old fixed 2 s).
    if (++silent_windows_ > kMaxWindowRetries && now_ns - last_chunk_ns_ >= kDownloadSilenceNs) {
      window_deadline_ns_ = INT64_MAX;
      offered_ = false;
      SaveProgress().IgnoreError();  // Ignored: the older count is as good for a resume
      SetState(uwb_v1_OtaState_OTA_STATE_FAILED, uwb_v1_OtaError_OTA_ERROR_DOWNLOAD, "no chunks: offer again to resume");
    } else {
      SaveProgress().IgnoreError();  // Ignored: as above
      gap_requested_at_ = UINT32_MAX;  // a gap in the window asked for now may ask again
      // Backed off: twice the retry time (at most window_timeout_ms) until a chunk comes.
      const int64_t doubled = RetryNs() * 2;
      retry_ns_ = doubled < window_timeout_ns_ ? doubled : window_timeout_ns_;
      backed_off_ = true;
      last_event_ns_ = now_ns;
      RequestWindow(now_ns);  // from the first missing byte
    }
  }
  int64_t next = INT64_MAX;
  if (state_ == uwb_v1_OtaState_OTA_STATE_DOWNLOADING && offered_) next = window_deadline_ns_;
  if (state_ == uwb_v1_OtaState_OTA_STATE_TRIAL && trial_deadline_ns_ < next) next = trial_deadline_ns_;
  if (repeats_left_ > 0) {
    const int64_t due = repeat_due_ns_ == kRepeatUnscheduled ? now_ns + kStatusRepeatNs : repeat_due_ns_;
    if (due < next) next = due;
  }
  return next;
}

}  // namespace uwb
